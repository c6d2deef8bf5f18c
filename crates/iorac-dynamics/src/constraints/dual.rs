//! Scalars with exact derivatives: forward-mode dual numbers, so that one generic
//! formula of a joint-space constraint yields its value, gradient and gradient rate.

use super::*;

// ---------------------------------------------------------------------------------------
// Scalars with derivatives (exact first and second derivatives of joint-space functions).

/// Real-number operations needed by the joint-space formulas; implemented by `f64` and by
/// forward-mode dual numbers, so that one generic formula yields the value, the gradient and
/// the gradient rate exactly.
pub(crate) trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    fn constant(x: f64) -> Self;
    fn sqrt(self) -> Self;
    fn sin(self) -> Self;
    fn cos(self) -> Self;
    /// `(sin, cos)` of `self`: the numbers of [`Real::sin`] and [`Real::cos`], with the
    /// sine and cosine of the underlying real computed once.
    fn sin_cos(self) -> (Self, Self) {
        (self.sin(), self.cos())
    }
    /// `self * constant(x)` without the products with the constant's zero derivatives: the
    /// same numbers (up to the sign of a zero derivative).
    fn scale(self, x: f64) -> Self;
    /// `self * self` with the product rule's two equal terms computed once (`a b + b a` is
    /// `2 (a b)` exactly): the same numbers.
    fn square(self) -> Self;
}

impl Real for f64 {
    fn constant(x: f64) -> Self {
        x
    }
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    fn sin(self) -> Self {
        f64::sin(self)
    }
    fn cos(self) -> Self {
        f64::cos(self)
    }
    fn sin_cos(self) -> (Self, Self) {
        f64::sin_cos(self)
    }
    fn scale(self, x: f64) -> Self {
        self * x
    }
    fn square(self) -> Self {
        self * self
    }
}

/// `re + eps * e` with `e^2 = 0`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Dual<T> {
    pub(crate) re: T,
    pub(crate) eps: T,
}

impl<T: Real> Add for Dual<T> {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Dual {
            re: self.re + o.re,
            eps: self.eps + o.eps,
        }
    }
}
impl<T: Real> Sub for Dual<T> {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        Dual {
            re: self.re - o.re,
            eps: self.eps - o.eps,
        }
    }
}
impl<T: Real> Mul for Dual<T> {
    type Output = Self;
    fn mul(self, o: Self) -> Self {
        Dual {
            re: self.re * o.re,
            eps: self.re * o.eps + self.eps * o.re,
        }
    }
}
impl<T: Real> Div for Dual<T> {
    type Output = Self;
    fn div(self, o: Self) -> Self {
        let re = self.re / o.re;
        Dual {
            re,
            eps: (self.eps - re * o.eps) / o.re,
        }
    }
}
impl<T: Real> Neg for Dual<T> {
    type Output = Self;
    fn neg(self) -> Self {
        Dual {
            re: -self.re,
            eps: -self.eps,
        }
    }
}
impl<T: Real> Real for Dual<T> {
    fn constant(x: f64) -> Self {
        Dual {
            re: T::constant(x),
            eps: T::constant(0.0),
        }
    }
    fn sqrt(self) -> Self {
        let s = self.re.sqrt();
        Dual {
            re: s,
            eps: self.eps / (s + s),
        }
    }
    fn sin(self) -> Self {
        Dual {
            re: self.re.sin(),
            eps: self.re.cos() * self.eps,
        }
    }
    fn cos(self) -> Self {
        Dual {
            re: self.re.cos(),
            eps: -(self.re.sin() * self.eps),
        }
    }
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = self.re.sin_cos();
        (
            Dual {
                re: s,
                eps: c * self.eps,
            },
            Dual {
                re: c,
                eps: -(s * self.eps),
            },
        )
    }
    fn scale(self, x: f64) -> Self {
        Dual {
            re: self.re.scale(x),
            eps: self.eps.scale(x),
        }
    }
    fn square(self) -> Self {
        let cross = self.re * self.eps;
        Dual {
            re: self.re.square(),
            eps: cross + cross,
        }
    }
}

/// `re + sum_k grad[k] e_k` with `e_j e_k = 0`: forward-mode derivatives along `N`
/// directions at once (one evaluation for a whole gradient; per direction the same
/// arithmetic as [`Dual`]).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Jet<T, const N: usize> {
    pub(crate) re: T,
    pub(crate) grad: [T; N],
}

impl<T: Real, const N: usize> Add for Jet<T, N> {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Jet {
            re: self.re + o.re,
            grad: std::array::from_fn(|k| self.grad[k] + o.grad[k]),
        }
    }
}
impl<T: Real, const N: usize> Sub for Jet<T, N> {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        Jet {
            re: self.re - o.re,
            grad: std::array::from_fn(|k| self.grad[k] - o.grad[k]),
        }
    }
}
impl<T: Real, const N: usize> Mul for Jet<T, N> {
    type Output = Self;
    // The product rule (clippy does not see through the closure).
    #[allow(clippy::suspicious_arithmetic_impl)]
    fn mul(self, o: Self) -> Self {
        Jet {
            re: self.re * o.re,
            grad: std::array::from_fn(|k| self.re * o.grad[k] + self.grad[k] * o.re),
        }
    }
}
impl<T: Real, const N: usize> Div for Jet<T, N> {
    type Output = Self;
    // The quotient rule (clippy does not see through the closure).
    #[allow(clippy::suspicious_arithmetic_impl)]
    fn div(self, o: Self) -> Self {
        let re = self.re / o.re;
        Jet {
            re,
            grad: std::array::from_fn(|k| (self.grad[k] - re * o.grad[k]) / o.re),
        }
    }
}
impl<T: Real, const N: usize> Neg for Jet<T, N> {
    type Output = Self;
    fn neg(self) -> Self {
        Jet {
            re: -self.re,
            grad: self.grad.map(|g| -g),
        }
    }
}
impl<T: Real, const N: usize> Real for Jet<T, N> {
    fn constant(x: f64) -> Self {
        Jet {
            re: T::constant(x),
            grad: [T::constant(0.0); N],
        }
    }
    fn sqrt(self) -> Self {
        let s = self.re.sqrt();
        Jet {
            re: s,
            grad: self.grad.map(|g| g / (s + s)),
        }
    }
    fn sin(self) -> Self {
        let c = self.re.cos();
        Jet {
            re: self.re.sin(),
            grad: self.grad.map(|g| c * g),
        }
    }
    fn cos(self) -> Self {
        let s = self.re.sin();
        Jet {
            re: self.re.cos(),
            grad: self.grad.map(|g| -(s * g)),
        }
    }
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = self.re.sin_cos();
        (
            Jet {
                re: s,
                grad: self.grad.map(|g| c * g),
            },
            Jet {
                re: c,
                grad: self.grad.map(|g| -(s * g)),
            },
        )
    }
    fn scale(self, x: f64) -> Self {
        Jet {
            re: self.re.scale(x),
            grad: self.grad.map(|g| g.scale(x)),
        }
    }
    fn square(self) -> Self {
        Jet {
            re: self.re.square(),
            grad: self.grad.map(|g| {
                let cross = self.re * g;
                cross + cross
            }),
        }
    }
}
