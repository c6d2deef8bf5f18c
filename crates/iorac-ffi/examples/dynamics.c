/* The multibody kernels of iorac from C: loads a URDF file, evaluates M(q), C(q, qdot) and
 * g(q) and the Slotine-Li torque tau = M a + C v + g at a state, reads each result in
 * place, and checks that the kernels agree: M symmetric, and tau equal to M a + C v + g
 * formed from the matrices (relative 1e-12). Exit code 0 if they do, 1 if not, 2 on an
 * error (its message on stderr).
 *
 * Build (from the repository root, after `cargo build --release -p iorac-ffi`):
 *   gcc -std=c11 -O2 -Icrates/iorac-ffi/include crates/iorac-ffi/examples/dynamics.c \
 *       target/release/libiorac_ffi.a -lpthread -ldl -lm -o target/iorac_dynamics
 *   target/iorac_dynamics models/upper_limb/upper_limb_exo.urdf
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "iorac.h"

static int check(IoracStatus status, const char *what) {
    if (status != IORAC_STATUS_OK) {
        fprintf(stderr, "%s: %s (%s)\n", what, iorac_last_error_message(),
                iorac_status_name(status));
        return 0;
    }
    return 1;
}

int main(int argc, char **argv) {
    if (argc != 2) {
        fprintf(stderr, "usage: %s ROBOT.urdf\n", argv[0]);
        return 2;
    }
    IoracModel *model = NULL;
    IoracDynamicsData *data = NULL;
    IoracModelDimensions dims = {0};
    if (!check(iorac_model_load_urdf(argv[1], &model), "load") ||
        !check(iorac_model_dimensions(model, &dims), "dimensions") ||
        !check(iorac_dynamics_data_create(model, &data), "workspace")) {
        iorac_model_destroy(model);
        return 2;
    }
    const size_t n = dims.n_coordinates;
    double *state = malloc(4 * (n ? n : 1) * sizeof(double));
    double *q = state, *qdot = state + n, *v = state + 2 * n, *a = state + 3 * n;
    for (size_t k = 0; k < n; ++k) {
        q[k] = 0.7 * sin(1.0 + (double)k);
        qdot[k] = 0.5 * cos(2.0 + (double)k);
        v[k] = 0.4 * sin(3.0 * (double)k);
        a[k] = 1.2 * cos(0.5 + (double)k);
    }
    const uint32_t christoffel = IORAC_FACTORISATION_CHRISTOFFEL;
    const double *mass = NULL, *coriolis = NULL, *gravity = NULL, *tau = NULL;
    int ok = check(iorac_inertia_matrix(model, data, q, n), "inertia matrix") &&
             check(iorac_coriolis_matrix(model, data, q, qdot, n, christoffel), "Coriolis") &&
             check(iorac_generalized_gravity(model, data, q, n), "gravity") &&
             check(iorac_inverse_dynamics(model, data, q, qdot, v, a, n, christoffel),
                   "inverse dynamics") &&
             check(iorac_dynamics_result(data, IORAC_DYNAMICS_RESULT_INERTIA_MATRIX, &mass, NULL,
                                         NULL),
                   "M") &&
             check(iorac_dynamics_result(data, IORAC_DYNAMICS_RESULT_CORIOLIS_MATRIX, &coriolis,
                                         NULL, NULL),
                   "C") &&
             check(iorac_dynamics_result(data, IORAC_DYNAMICS_RESULT_GRAVITY, &gravity, NULL,
                                         NULL),
                   "g") &&
             check(iorac_dynamics_result(data, IORAC_DYNAMICS_RESULT_TORQUE, &tau, NULL, NULL),
                   "tau");
    int agree = 1;
    if (ok) {
        /* Column-major: entry (i, j) at [i + j n]. */
        double worst_symmetry = 0.0, worst_torque = 0.0, scale = 1.0;
        for (size_t i = 0; i < n; ++i) {
            double sum = gravity[i];
            for (size_t j = 0; j < n; ++j) {
                sum += mass[i + j * n] * a[j] + coriolis[i + j * n] * v[j];
                worst_symmetry = fmax(worst_symmetry, fabs(mass[i + j * n] - mass[j + i * n]));
                scale = fmax(scale, fabs(mass[i + j * n]));
            }
            worst_torque = fmax(worst_torque, fabs(sum - tau[i]));
            scale = fmax(scale, fabs(tau[i]));
        }
        printf("%s: %zu coordinates, %zu bodies\n", argv[1], n, dims.n_bodies);
        printf("|M - M^T| max %.3e, |M a + C v + g - tau| max %.3e (scale %.3e)\n",
               worst_symmetry, worst_torque, scale);
        agree = worst_symmetry <= 1e-12 * scale && worst_torque <= 1e-12 * scale;
        printf("%s\n", agree ? "the kernels agree" : "the kernels DISAGREE");
    }
    free(state);
    iorac_dynamics_data_destroy(data);
    iorac_model_destroy(model);
    return ok ? (agree ? 0 : 1) : 2;
}
