/* Writes at an absolute CLOCK_MONOTONIC instant, for emulators/emitter.py (built by `make venv`).
 *
 * Called through ctypes, which releases Python's interpreter lock for the whole call: the sleep,
 * the spin and the writes happen whatever the harness's other threads are doing (a garbage
 * collection, a scan being computed), so a write is never late for want of the lock.
 *
 * Sleeps to `deadline_ns - spin_ns` (absolute, so a late wake-up does not shift later ones),
 * spins to `deadline_ns`, then writes each of the `count` buffers to its descriptor in order.
 * `results[i]` is the bytes written or -errno; `*written_ns` is the clock as the last returned.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <stdint.h>
#include <time.h>
#include <unistd.h>

static int64_t now_ns(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

void pace_write(int count, const int *fds, const char *const *bufs, const long *lens,
                long *results, int64_t deadline_ns, int64_t spin_ns, int64_t *written_ns) {
    int64_t wake = deadline_ns - spin_ns;
    struct timespec ts = {wake / 1000000000, wake % 1000000000};
    if (wake > now_ns()) {
        while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR) {
        }
    }
    while (now_ns() < deadline_ns) {
    }
    for (int i = 0; i < count; i++) {
        ssize_t n = write(fds[i], bufs[i], (size_t)lens[i]);
        results[i] = n < 0 ? -(long)errno : (long)n;
    }
    *written_ns = now_ns();
}
