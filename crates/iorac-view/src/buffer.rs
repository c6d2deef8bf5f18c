//! Number arrays in the replay's JSON document: little-endian bytes in base64, with their
//! element type and length (`{"dtype": "f64", "length": 3, "base64": "..."}`), so that
//! joint angles keep every bit (`f64`) and plot and belief tracks take half the room
//! (`f32`).

use base64::engine::general_purpose::STANDARD;
use base64::Engine;
use serde::Serialize;

/// A typed number array.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Buffer {
    /// `f64`, `f32` or `u32`.
    pub dtype: &'static str,
    /// Number of elements.
    pub length: usize,
    /// The little-endian bytes, base64.
    pub base64: String,
}

impl Buffer {
    /// Doubles, exactly.
    pub fn f64(values: &[f64]) -> Self {
        let bytes: Vec<u8> = values.iter().flat_map(|x| x.to_le_bytes()).collect();
        Self::of("f64", values.len(), &bytes)
    }
    /// Singles (rounded to nearest; NaN stays NaN).
    pub fn f32(values: &[f64]) -> Self {
        let bytes: Vec<u8> = values
            .iter()
            .flat_map(|&x| (x as f32).to_le_bytes())
            .collect();
        Self::of("f32", values.len(), &bytes)
    }
    /// Singles as they are.
    pub fn f32_exact(values: &[f32]) -> Self {
        let bytes: Vec<u8> = values.iter().flat_map(|x| x.to_le_bytes()).collect();
        Self::of("f32", values.len(), &bytes)
    }
    /// Unsigned 32-bit integers.
    pub fn u32(values: &[u32]) -> Self {
        let bytes: Vec<u8> = values.iter().flat_map(|x| x.to_le_bytes()).collect();
        Self::of("u32", values.len(), &bytes)
    }
    fn of(dtype: &'static str, length: usize, bytes: &[u8]) -> Self {
        Self {
            dtype,
            length,
            base64: STANDARD.encode(bytes),
        }
    }
}

/// Bytes that `count` elements of `element_bytes` each take in the document (base64).
pub fn encoded_bytes(count: usize, element_bytes: usize) -> usize {
    (count * element_bytes).div_ceil(3) * 4
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn doubles_round_trip_bit_for_bit() {
        let x = [0.1, -2.5e-7, f64::MAX, 1.0 / 3.0];
        let b = Buffer::f64(&x);
        assert_eq!((b.dtype, b.length), ("f64", 4));
        assert_eq!(b.base64.len(), encoded_bytes(4, 8));
        let bytes = STANDARD.decode(&b.base64).unwrap();
        let back: Vec<f64> = bytes
            .chunks(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(back, x);
    }

    #[test]
    fn singles_and_integers_are_little_endian() {
        assert_eq!(
            Buffer::f32(&[1.0]).base64,
            STANDARD.encode(1.0f32.to_le_bytes())
        );
        assert_eq!(
            Buffer::u32(&[1, 2]).base64,
            STANDARD.encode([1, 0, 0, 0, 2, 0, 0, 0])
        );
        assert_eq!(Buffer::f32_exact(&[0.5]).base64, Buffer::f32(&[0.5]).base64);
    }
}
