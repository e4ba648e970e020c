/* examples/c/main.c: the exported tdsmc controller closing the loop around the exported FARA AT2
 * closed-form plant, in C.
 *
 * Build: `make` in examples/c (it runs `tdsmc export-c --plant --out gen` first), or by hand:
 *     tdsmc export-c --scenario paper --plant --out gen
 *     cc -std=c99 -O2 -ffp-contract=off -Igen main.c gen/tdsmc_ctrl.c gen/tdsmc_plant.c -lm
 *
 * ./tdsmc_example            the scenario's run (20 s for the paper's) as fast as the machine
 *                            goes; prints the RMSE per joint over the scenario's window
 * ./tdsmc_example --rt S [--rate HZ] [--samples FILE]
 *                            S seconds on the wall clock at HZ (default 1000), each period
 *                            started by clock_nanosleep on an absolute deadline; prints the
 *                            controller step's time percentiles, the wake-up latency and the
 *                            deadline misses; FILE receives one line per sample:
 *                            "step_ns wake_latency_ns busy_ns"
 *                            Before the loop it locks the process's memory (mlockall) and asks
 *                            for SCHED_FIFO priority 80 where the system permits (root, or
 *                            an rtprio limit); it prints which took effect ("real-time setup:")
 *                            and runs as it is otherwise. --no-rt-setup skips both.
 *
 * Exit status: 0 ok, 1 the run failed (a step error, a diverged plant, a clock error), 2 usage.
 */
#define _POSIX_C_SOURCE 200809L

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <errno.h>
#include <sched.h>
#include <string.h>
#include <sys/mman.h>
#include <time.h>

#include "tdsmc_ctrl.h"
#include "tdsmc_plant.h"

#if TDSMC_CTRL_N_DOF != TDSMC_PLANT_N_DOF
#error "the controller and the plant have different numbers of joints"
#endif
#define N TDSMC_CTRL_N_DOF

typedef struct {
    tdsmc_ctrl_state ctrl;
    double q[N], qd[N], q_ref[N], qd_ref[N], qdd_ref[N], q_ref_prev[N], tau[N];
    long k;
} loop_state;

static void loop_init(loop_state *s)
{
    tdsmc_ctrl_init(&s->ctrl);
    s->k = 0;
}

/* one sample: reference, controller, plant; returns 0 or an error code; *step_ns gets the time
   of the controller step alone when timing is asked for */
static int loop_sample(loop_state *s, int timing, double *step_ns)
{
    double t = (double)s->k * TDSMC_CTRL_SAMPLE_TIME_S;
    struct timespec a, b;
    int i, code;
    if (tdsmc_plant_reference(t, s->k ? s->q_ref_prev : NULL, s->q_ref, s->qd_ref, s->qdd_ref)) {
        fprintf(stderr, "the reference is out of reach or singular at t = %g s\n", t);
        return 1;
    }
    if (s->k == 0) tdsmc_plant_initial_state(s->q_ref, s->q, s->qd);
    for (i = 0; i < N; i++) {
        if (!(fabs(s->q[i]) <= TDSMC_PLANT_MAX_ABS_Q && fabs(s->qd[i]) <= TDSMC_PLANT_MAX_ABS_QD)) {
            fprintf(stderr, "the plant diverged at t = %g s\n", t);
            return 1;
        }
    }
    if (timing) clock_gettime(CLOCK_MONOTONIC, &a);
    code = tdsmc_ctrl_step(&s->ctrl, t, s->q, s->qd, s->q_ref, s->qd_ref, s->qdd_ref, s->tau);
    if (timing) {
        clock_gettime(CLOCK_MONOTONIC, &b);
        *step_ns = (double)(b.tv_sec - a.tv_sec) * 1e9 + (double)(b.tv_nsec - a.tv_nsec);
    }
    if (code != TDSMC_CTRL_OK) {
        fprintf(stderr, "the controller step returned %d at t = %g s\n", code, t);
        return 1;
    }
    return 0;
}

static void loop_advance(loop_state *s)
{
    memcpy(s->q_ref_prev, s->q_ref, sizeof s->q_ref);
    tdsmc_plant_advance(s->k, s->q, s->qd, s->tau);
    s->k++;
}

/* the scenario's run as fast as possible; prints the RMSE over the scenario's window */
static int run_simulation(void)
{
    loop_state s;
    double sum[N] = {0.0};
    long count = 0, k;
    int i;
    loop_init(&s);
    for (k = 0; k < TDSMC_PLANT_N_STEPS; k++) {
        double t = (double)k * TDSMC_CTRL_SAMPLE_TIME_S;
        if (loop_sample(&s, 0, NULL)) return 1;
        if (t >= TDSMC_PLANT_RMSE_T0 - 1e-12 && t <= TDSMC_PLANT_RMSE_T1 + 1e-12) {
            for (i = 0; i < N; i++) {
                double e = s.q[i] - s.q_ref[i];
                sum[i] += e * e;
            }
            count++;
        }
        if (k == TDSMC_PLANT_N_STEPS - 1) break;
        loop_advance(&s);
    }
    printf("samples %ld, duration %.17g s, RMSE window %g-%g s (%ld samples)\n",
           TDSMC_PLANT_N_STEPS, TDSMC_PLANT_DURATION_S, TDSMC_PLANT_RMSE_T0, TDSMC_PLANT_RMSE_T1,
           count);
    printf("RMSE [rad]:");
    for (i = 0; i < N; i++) printf(" %.17g", count ? sqrt(sum[i] / (double)count) : NAN);
    printf("\n");
    return 0;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double percentile(const double *sorted, long n, double p)
{
    long i = (long)ceil(p / 100.0 * (double)n) - 1;
    if (i < 0) i = 0;
    if (i >= n) i = n - 1;
    return sorted[i];
}

static double ns_between(const struct timespec *a, const struct timespec *b)
{
    return (double)(b->tv_sec - a->tv_sec) * 1e9 + (double)(b->tv_nsec - a->tv_nsec);
}

static void add_ns(struct timespec *t, long ns)
{
    t->tv_nsec += ns;
    while (t->tv_nsec >= 1000000000L) {
        t->tv_nsec -= 1000000000L;
        t->tv_sec++;
    }
}

/* mlockall and SCHED_FIFO where permitted; prints what took effect */
static void rt_setup(int wanted)
{
    char lock[96], fifo[96];
    struct sched_param sp;
    if (!wanted) {
        printf("real-time setup: skipped (--no-rt-setup)\n");
        return;
    }
    if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
        strcpy(lock, "mlockall on");
    } else {
        sprintf(lock, "mlockall off (%.60s)", strerror(errno));
    }
    memset(&sp, 0, sizeof sp);
    sp.sched_priority = 80;
    if (sched_setscheduler(0, SCHED_FIFO, &sp) == 0) {
        strcpy(fifo, "SCHED_FIFO 80 on");
    } else {
        sprintf(fifo, "SCHED_FIFO off (%.60s)", strerror(errno));
    }
    printf("real-time setup: %s, %s\n", lock, fifo);
}

/* the real-time loop: clock_nanosleep to absolute deadlines, one sample per period */
static int run_realtime(double seconds, double rate, const char *samples_path, int setup)
{
    long n = (long)floor(seconds * rate + 0.5), k, misses = 0;
    long period_ns = (long)floor(1e9 / rate + 0.5);
    double *step_ns, *wake_ns, *busy_ns, *sorted;
    struct timespec deadline, now, done;
    loop_state s;
    FILE *f = NULL;
    int rc = 0;
    if (n < 1) {
        fprintf(stderr, "--rt: expected at least one period\n");
        return 2;
    }
    if (rate != 1.0 / TDSMC_CTRL_SAMPLE_TIME_S) {
        fprintf(stderr, "note: the controller was generated for %g Hz; running at %g Hz\n",
                1.0 / TDSMC_CTRL_SAMPLE_TIME_S, rate);
    }
    step_ns = malloc((size_t)n * sizeof *step_ns);
    wake_ns = malloc((size_t)n * sizeof *wake_ns);
    busy_ns = malloc((size_t)n * sizeof *busy_ns);
    sorted = malloc((size_t)n * sizeof *sorted);
    if (!step_ns || !wake_ns || !busy_ns || !sorted) {
        fprintf(stderr, "out of memory\n");
        free(step_ns); free(wake_ns); free(busy_ns); free(sorted);
        return 1;
    }
    memset(step_ns, 0, (size_t)n * sizeof *step_ns); /* touch every page before the loop */
    memset(wake_ns, 0, (size_t)n * sizeof *wake_ns);
    memset(busy_ns, 0, (size_t)n * sizeof *busy_ns);
    memset(sorted, 0, (size_t)n * sizeof *sorted);
    rt_setup(setup);
    loop_init(&s);
    clock_gettime(CLOCK_MONOTONIC, &deadline);
    add_ns(&deadline, period_ns);
    for (k = 0; k < n; k++) {
        int err;
        do {
            err = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &deadline, NULL);
        } while (err == 4 /* EINTR */);
        if (err) {
            fprintf(stderr, "clock_nanosleep failed (%d)\n", err);
            rc = 1;
            break;
        }
        clock_gettime(CLOCK_MONOTONIC, &now);
        wake_ns[k] = ns_between(&deadline, &now);
        if (loop_sample(&s, 1, &step_ns[k])) {
            rc = 1;
            break;
        }
        loop_advance(&s);
        clock_gettime(CLOCK_MONOTONIC, &done);
        busy_ns[k] = ns_between(&deadline, &done);
        add_ns(&deadline, period_ns);
        if (ns_between(&deadline, &done) > 0) { /* the work ran past the next deadline */
            misses++;
            while (ns_between(&deadline, &done) > 0) add_ns(&deadline, period_ns); /* skip */
        }
    }
    n = k;
    if (n > 0) {
        memcpy(sorted, step_ns, (size_t)n * sizeof *sorted);
        qsort(sorted, (size_t)n, sizeof *sorted, cmp_double);
        printf("native C loop: %ld periods at %g Hz\n", n, rate);
        printf("step time [us]: p50 %.3f p99 %.3f p99.9 %.3f max %.3f\n",
               percentile(sorted, n, 50) / 1e3, percentile(sorted, n, 99) / 1e3,
               percentile(sorted, n, 99.9) / 1e3, sorted[n - 1] / 1e3);
        memcpy(sorted, wake_ns, (size_t)n * sizeof *sorted);
        qsort(sorted, (size_t)n, sizeof *sorted, cmp_double);
        printf("wake-up latency [us]: p50 %.3f p99 %.3f p99.9 %.3f max %.3f\n",
               percentile(sorted, n, 50) / 1e3, percentile(sorted, n, 99) / 1e3,
               percentile(sorted, n, 99.9) / 1e3, sorted[n - 1] / 1e3);
        printf("deadline misses: %ld\n", misses);
    }
    if (samples_path != NULL) {
        f = fopen(samples_path, "w");
        if (f == NULL) {
            perror(samples_path);
            rc = 1;
        } else {
            for (k = 0; k < n; k++) fprintf(f, "%.0f %.0f %.0f\n", step_ns[k], wake_ns[k], busy_ns[k]);
            if (fclose(f) != 0) rc = 1;
        }
    }
    free(step_ns);
    free(wake_ns);
    free(busy_ns);
    free(sorted);
    return rc;
}

static int usage(const char *argv0)
{
    fprintf(stderr, "usage: %s [--rt SECONDS [--rate HZ] [--samples FILE] [--no-rt-setup]]\n",
            argv0);
    return 2;
}

int main(int argc, char **argv)
{
    double seconds = -1.0, rate = 1.0 / TDSMC_CTRL_SAMPLE_TIME_S;
    const char *samples = NULL;
    int i, setup = 1;
    for (i = 1; i < argc; i++) {
        char *end = NULL;
        if (strcmp(argv[i], "--rt") == 0 && i + 1 < argc) {
            seconds = strtod(argv[++i], &end);
            if (*end != '\0' || !(seconds > 0.0 && seconds <= 86400.0)) return usage(argv[0]);
        } else if (strcmp(argv[i], "--rate") == 0 && i + 1 < argc) {
            rate = strtod(argv[++i], &end);
            if (*end != '\0' || !(rate >= 1.0 && rate <= 100000.0)) return usage(argv[0]);
        } else if (strcmp(argv[i], "--samples") == 0 && i + 1 < argc) {
            samples = argv[++i];
        } else if (strcmp(argv[i], "--no-rt-setup") == 0) {
            setup = 0;
        } else {
            return usage(argv[0]);
        }
    }
    if (seconds > 0.0) return run_realtime(seconds, rate, samples, setup);
    return run_simulation();
}
