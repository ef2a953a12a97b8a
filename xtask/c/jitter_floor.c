/* The floor of a 1 kHz loop's wake-up lateness on this machine: the same absolute-deadline
   clock_nanosleep and busy-wait as fmc_rt::DeadlinePacer, in C, with the same settings
   (SCHED_FIFO priority, mlockall, CPU), printing the same JSON line as
   `cargo run -p fmc-rt --example jitter`. Usage: jitter_floor SECONDS RATE_HZ SPIN_US PRIORITY LOCK CPU
   (PRIORITY 0: none; LOCK 0/1; CPU -1: none). */
#define _GNU_SOURCE
#include <sched.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/mman.h>
#include <time.h>

static long long ns(const struct timespec *t) { return (long long)t->tv_sec * 1000000000LL + t->tv_nsec; }
static struct timespec ts(long long n) { struct timespec t = { n / 1000000000LL, n % 1000000000LL }; return t; }
static int cmp(const void *a, const void *b) { long long x = *(const long long *)a, y = *(const long long *)b; return (x > y) - (x < y); }

int main(int argc, char **argv) {
    if (argc < 7) { fprintf(stderr, "usage: %s SECONDS RATE SPIN_US PRIORITY LOCK CPU\n", argv[0]); return 2; }
    double seconds = atof(argv[1]), rate = atof(argv[2]);
    long long spin = atoll(argv[3]) * 1000LL, period = (long long)(1e9 / rate);
    int prio = atoi(argv[4]), lock = atoi(argv[5]), cpu = atoi(argv[6]);
    const char *p_ok = "not asked", *l_ok = "not asked", *c_ok = "not asked";
    if (lock) l_ok = mlockall(MCL_CURRENT | MCL_FUTURE) == 0 ? "ok" : "failed";
    if (cpu >= 0) { cpu_set_t s; CPU_ZERO(&s); CPU_SET(cpu, &s); c_ok = sched_setaffinity(0, sizeof s, &s) == 0 ? "ok" : "failed"; }
    if (prio > 0) { struct sched_param sp = { .sched_priority = prio }; p_ok = sched_setscheduler(0, SCHED_FIFO, &sp) == 0 ? "ok" : "failed"; }
    long n = (long)(seconds * rate + 0.5);
    long long *late = malloc(sizeof(long long) * (size_t)n);
    struct timespec now; clock_gettime(CLOCK_MONOTONIC, &now);
    long long deadline = ns(&now) + period;
    for (long k = 0; k < n; k++) {
        struct timespec wake = ts(deadline - spin);
        while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &wake, NULL) != 0) {}
        do clock_gettime(CLOCK_MONOTONIC, &now); while (ns(&now) < deadline);
        late[k] = ns(&now) - deadline;
        deadline += period;
    }
    qsort(late, (size_t)n, sizeof(long long), cmp);
    long over = 0; for (long k = 0; k < n; k++) if (late[k] > period) over++;
    printf("{\"mode\":\"c-floor\",\"cycles\":%ld,\"p50_us\":%.1f,\"p99_us\":%.1f,\"max_us\":%.1f,\"overruns\":%ld,"
           "\"settings\":{\"priority\":\"%s\",\"lock_memory\":\"%s\",\"cpu\":\"%s\",\"spin_us\":%lld}}\n",
           n, late[(long)((n - 1) * 0.5 + 0.5)] / 1e3, late[(long)((n - 1) * 0.99 + 0.5)] / 1e3, late[n - 1] / 1e3, over,
           p_ok, l_ok, c_ok, spin / 1000);
    free(late);
    return 0;
}
