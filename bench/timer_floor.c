/* Timer floor of bench/loop.py: a C loop that sleeps to each tick's deadline and does nothing else.
 *
 *     timer_floor RATE_HZ SECONDS SPIN_US
 *
 * Tick k is due at start + k / RATE_HZ; the loop sleeps (clock_nanosleep, absolute, CLOCK_MONOTONIC)
 * until SPIN_US before it, then spins on the clock, as conductor.timing.WallClock does. A tick that
 * starts more than a period late re-phases the schedule, as WallClock does. Writes every tick's
 * lateness [s] to stdout as native doubles, and nothing else.
 */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

int main(int argc, char **argv) {
    if (argc != 4) {
        fprintf(stderr, "usage: %s RATE_HZ SECONDS SPIN_US\n", argv[0]);
        return 2;
    }
    double period = 1.0 / atof(argv[1]), spin = atof(argv[3]) * 1e-6;
    long ticks = (long)(atof(argv[2]) / period + 0.5);
    double *late = malloc(ticks * sizeof *late);
    if (late == NULL) return 1;
    double start = now();
    for (long k = 0; k < ticks; k++) {
        double due = start + k * period, wake = due - spin, t;
        if (wake > now()) {
            struct timespec ts = {(time_t)wake, (long)((wake - (time_t)wake) * 1e9)};
            clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL);
        }
        while ((t = now()) < due) {
        }
        late[k] = t - due;
        if (late[k] > period) start += late[k];
    }
    fwrite(late, sizeof *late, ticks, stdout);
    free(late);
    return 0;
}
