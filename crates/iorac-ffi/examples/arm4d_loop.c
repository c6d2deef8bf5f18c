/* Closes the Arm4D IO-RAC loop of scenarios/fig2.toml from C: the controller at 250 Hz
 * against the library's simulated plant, integrated by RK4 at 500 Hz with the motor command
 * held, on the schedule of `iorac run` (samples t_n = (n - 1) h; the controller at
 * n = 2, 4, ...; zero command during the first step). Prints the RMS tracking error
 * eps = q - r per joint over the window [60, 300] s of the 500 Hz samples.
 *
 * Build (from the repository root, after `cargo build --release -p iorac-ffi`):
 *   gcc -O2 -Icrates/iorac-ffi/include crates/iorac-ffi/examples/arm4d_loop.c \
 *       target/release/libiorac_ffi.a -lpthread -ldl -lm -o target/arm4d_loop
 *   target/arm4d_loop [scenarios/fig2.toml]
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "iorac.h"

#define MAX_DOF 16

static int check(IoracStatus status, const char *what) {
    if (status != IORAC_STATUS_OK) {
        fprintf(stderr, "error: %s: %s: %s\n", what, iorac_status_name(status),
                iorac_last_error_message());
        return 1;
    }
    return 0;
}

int main(int argc, char **argv) {
    const char *path = argc > 1 ? argv[1] : "scenarios/fig2.toml";
    const double window_start = 60.0, window_end = 300.0;

    /* Set-up (allocates): outside any real-time loop. */
    IoracScenario *scenario = NULL;
    IoracController *controller = NULL;
    IoracPlant *plant = NULL;
    if (check(iorac_scenario_load(path, NULL, &scenario), "load scenario")) return 1;
    if (check(iorac_controller_create(scenario, 0, &controller), "create controller")) return 1;
    if (check(iorac_plant_create(scenario, &plant), "create plant")) return 1;
    IoracDimensions dim;
    IoracTiming timing;
    iorac_scenario_dimensions(scenario, &dim);
    iorac_scenario_timing(scenario, &timing);
    if (dim.n_coordinates > MAX_DOF || dim.n_controlled != dim.n_coordinates ||
        dim.n_motors > MAX_DOF) {
        fprintf(stderr, "error: this example expects a tree of at most %d joints\n", MAX_DOF);
        return 1;
    }
    size_t n = dim.n_coordinates, nu = dim.n_motors;
    double q[MAX_DOF], qdot[MAX_DOF], r[MAX_DOF], rdot[MAX_DOF], rddot[MAX_DOF];
    double u[MAX_DOF] = {0}, w[MAX_DOF], motor[MAX_DOF], sum_sq[MAX_DOF] = {0};
    size_t in_window = 0;
    double t = 0.0;

    /* The loop: per plant sample, the controller every control_every samples. */
    for (size_t k = 1; k <= timing.samples; ++k) {
        if (check(iorac_plant_state(plant, &t, q, qdot, n), "plant state")) return 1;
        t = (double)(k - 1) / timing.sim_rate_hz;
        if (check(iorac_scenario_reference(scenario, t, r, rdot, rddot, n), "reference")) return 1;
        if (k % timing.control_every == 0) {
            IoracStatus s = iorac_controller_step(controller, t, q, qdot, n, r, rdot, rddot, n, u, nu);
            if (check(s, "controller step")) return 1;
        }
        if (t >= window_start && t <= window_end) {
            for (size_t j = 0; j < n; ++j) sum_sq[j] += (q[j] - r[j]) * (q[j] - r[j]);
            ++in_window;
        }
        if (k == timing.samples) break;
        if (check(iorac_scenario_disturbance(scenario, t, w, nu), "disturbance")) return 1;
        for (size_t i = 0; i < nu; ++i) motor[i] = u[i] + w[i];
        if (check(iorac_plant_step(plant, motor, nu, timing.sim_step_s), "plant step")) return 1;
    }

    double p_hat[64];
    if (dim.n_parameters <= 64 &&
        iorac_controller_output(controller, IORAC_QUANTITY_PARAMETER_ESTIMATE, p_hat,
                                dim.n_parameters) == IORAC_STATUS_OK) {
        printf("final p_hat:");
        for (size_t i = 0; i < dim.n_parameters; ++i) printf(" %.17g", p_hat[i]);
        printf("\n");
    }
    printf("RMS tracking error over [%g, %g] s (rad):", window_start, window_end);
    for (size_t j = 0; j < n; ++j) printf(" %.17g", sqrt(sum_sq[j] / (double)in_window));
    printf("\n");

    iorac_plant_destroy(plant);
    iorac_controller_destroy(controller);
    iorac_scenario_destroy(scenario);
    return 0;
}
