/* STREAM triad a[i] = b[i] + s * c[i] on arrays far larger than the caches: the
 * machine's sustainable memory bandwidth, which run/bench compares MatMult with.
 * Prints the best of 20 repetitions in GB/s (24 bytes moved per element, as STREAM
 * counts them). Usage: stream [elements], default 2e7 (480 MB in all). */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}

int main(int argc, char **argv) {
    long n = argc > 1 ? atol(argv[1]) : 20000000L;
    if (n < 1000000L || n > 1000000000L) {
        fprintf(stderr, "stream: elements must be in [1e6, 1e9], got %ld\n", n);
        return 2;
    }
    double *a = malloc(n * sizeof *a), *b = malloc(n * sizeof *b), *c = malloc(n * sizeof *c);
    if (!a || !b || !c) {
        fprintf(stderr, "stream: cannot allocate %ld elements\n", n);
        return 2;
    }
    for (long i = 0; i < n; i++) { a[i] = 0.0; b[i] = 1.0; c[i] = 2.0; }
    double best = 1e30, s = 3.0;
    for (int k = 0; k < 20; k++) {
        double t = now();
        for (long i = 0; i < n; i++) a[i] = b[i] + s * c[i];
        t = now() - t;
        if (t < best) best = t;
    }
    if (a[n / 2] != 7.0) { fprintf(stderr, "stream: wrong result\n"); return 1; }
    printf("%.3f\n", 24.0 * n / best / 1e9);
    free(a); free(b); free(c);
    return 0;
}
