/* Timing harness of iorac_controller_step on the Arm4D scenario (scenarios/fig2.toml):
 * closes the loop against the simulated plant for the scenario's warm-up of 2 s, then times
 * ROUNDS rounds of BATCH steps each on recorded closed-loop states and prints the median
 * time per step (ns). Not a test: speed is measured here, asserted nowhere.
 *
 *   gcc -O2 -Icrates/iorac-ffi/include crates/iorac-ffi/examples/step_timing.c \
 *       target/release/libiorac_ffi.a -lpthread -ldl -lm -o target/iorac_step_timing
 *   target/iorac_step_timing scenarios/fig2.toml
 */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "iorac.h"

#define ROUNDS 101
#define BATCH 1000
#define N 4

static double now_ns(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

static int compare(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv) {
    const char *path = argc > 1 ? argv[1] : "scenarios/fig2.toml";
    IoracScenario *scenario = NULL;
    IoracController *controller = NULL;
    IoracPlant *plant = NULL;
    if (iorac_scenario_load(path, NULL, &scenario) != IORAC_STATUS_OK ||
        iorac_controller_create(scenario, 0, &controller) != IORAC_STATUS_OK ||
        iorac_plant_create(scenario, &plant) != IORAC_STATUS_OK) {
        fprintf(stderr, "error: %s\n", iorac_last_error_message());
        return 1;
    }
    IoracTiming timing;
    iorac_scenario_timing(scenario, &timing);
    static double q[BATCH][N], qdot[BATCH][N], r[BATCH][N], rdot[BATCH][N], rddot[BATCH][N];
    double u[N] = {0}, t = 0.0;
    /* Record BATCH closed-loop control instants (2 s at 500 Hz). */
    for (size_t k = 1, i = 0; i < BATCH; ++k) {
        t = (double)(k - 1) / timing.sim_rate_hz;
        iorac_plant_state(plant, NULL, q[i], qdot[i], N);
        iorac_scenario_reference(scenario, t, r[i], rdot[i], rddot[i], N);
        if (k % timing.control_every == 0) {
            if (iorac_controller_step(controller, t, q[i], qdot[i], N, r[i], rdot[i], rddot[i], N,
                                      u, N) != IORAC_STATUS_OK) {
                fprintf(stderr, "error: %s\n", iorac_last_error_message());
                return 1;
            }
            ++i;
        }
        iorac_plant_step(plant, u, N, timing.sim_step_s);
    }
    double per_step[ROUNDS], checksum = 0.0;
    for (int round = 0; round < ROUNDS; ++round) {
        double start = now_ns();
        for (int i = 0; i < BATCH; ++i) {
            iorac_controller_step(controller, 2.0 + i * timing.control_period_s, q[i], qdot[i], N,
                                  r[i], rdot[i], rddot[i], N, u, N);
            checksum += u[0];
        }
        per_step[round] = (now_ns() - start) / BATCH;
    }
    qsort(per_step, ROUNDS, sizeof(double), compare);
    printf("iorac_controller_step (Arm4D, 4 joints, 7 parameters): median %.0f ns per step "
           "(%d rounds of %d; min %.0f, max %.0f; checksum %.3g)\n",
           per_step[ROUNDS / 2], ROUNDS, BATCH, per_step[0], per_step[ROUNDS - 1], checksum);
    iorac_plant_destroy(plant);
    iorac_controller_destroy(controller);
    iorac_scenario_destroy(scenario);
    return 0;
}
