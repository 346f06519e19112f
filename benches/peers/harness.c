/* Timing and dump harness for one peer function (compiled as C, or as C++ for SymForce).
 *
 * The peer provides (in its own translation unit, so nothing is inlined into the loop):
 *     void peer_eval(const double* s, const double* u, const double* p, double* out);
 *
 * Ring file (written by run.py): 8 little-endian int64 {ring, ns, nu, np, nout, stride_s,
 * stride_u, 0}, then ring * stride_s doubles (states), ring * stride_u doubles (inputs), np
 * doubles (runtime parameters; 0 when baked into the code). Strides are multiples of 8 doubles
 * and every block is 64-byte aligned in memory.
 *
 *   harness dump RING OUT             evaluate every ring entry once, write ring * nout doubles
 *   harness time RING SECONDS SIZE    samples of SIZE consecutive calls through the ring for
 *                                     SECONDS (after 0.2 s of warm-up); prints one JSON line with
 *                                     the median and min over samples of ns per call
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#ifdef __cplusplus
extern "C"
#endif
    void
    peer_eval(const double* s, const double* u, const double* p, double* out);

static double* alloc_doubles(size_t count) {
  void* ptr = NULL;
  size_t bytes = (count * sizeof(double) + 63) / 64 * 64;
  if (bytes == 0) bytes = 64;
  if (posix_memalign(&ptr, 64, bytes) != 0) {
    fprintf(stderr, "out of memory\n");
    exit(2);
  }
  memset(ptr, 0, bytes);
  return (double*)ptr;
}

static double now_ns(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec * 1e9 + (double)t.tv_nsec;
}

static int cmp_double(const void* a, const void* b) {
  double x = *(const double*)a, y = *(const double*)b;
  return (x > y) - (x < y);
}

static void read_exact(FILE* f, void* dst, size_t bytes, const char* what) {
  if (fread(dst, 1, bytes, f) != bytes) {
    fprintf(stderr, "ring file: short read (%s)\n", what);
    exit(2);
  }
}

int main(int argc, char** argv) {
  if (argc < 4) {
    fprintf(stderr, "usage: %s dump RING OUT | time RING SECONDS SIZE\n", argv[0]);
    return 2;
  }
  FILE* f = fopen(argv[2], "rb");
  if (!f) {
    perror(argv[2]);
    return 2;
  }
  int64_t h[8];
  read_exact(f, h, sizeof h, "header");
  size_t ring = (size_t)h[0], np = (size_t)h[3], nout = (size_t)h[4];
  size_t ss = (size_t)h[5], su = (size_t)h[6];
  double* S = alloc_doubles(ring * ss);
  double* U = alloc_doubles(ring * su);
  double* P = alloc_doubles(np);
  read_exact(f, S, ring * ss * sizeof(double), "states");
  read_exact(f, U, ring * su * sizeof(double), "inputs");
  read_exact(f, P, np * sizeof(double), "params");
  fclose(f);
  if (ring == 0 || (ring & (ring - 1)) != 0) {
    fprintf(stderr, "ring size must be a power of two\n");
    return 2;
  }
  double* out = alloc_doubles(nout);

  if (strcmp(argv[1], "dump") == 0) {
    FILE* o = fopen(argv[3], "wb");
    if (!o) {
      perror(argv[3]);
      return 2;
    }
    for (size_t i = 0; i < ring; i++) {
      for (size_t k = 0; k < nout; k++) out[k] = 0.0 / 0.0; /* unwritten -> NaN */
      peer_eval(S + i * ss, U + i * su, P, out);
      fwrite(out, sizeof(double), nout, o);
    }
    fclose(o);
    return 0;
  }
  if (strcmp(argv[1], "time") != 0 || argc < 5) {
    fprintf(stderr, "unknown mode\n");
    return 2;
  }
  double seconds = atof(argv[3]);
  size_t size = (size_t)atol(argv[4]);
  size_t mask = ring - 1, cur = 0;

  /* One sample: SIZE calls; the ring index passes through an empty asm so the compiler cannot
   * know which entry is read, and a memory clobber after each call keeps every store. */
#define SAMPLE()                                              \
  for (size_t k = 0; k < size; k++) {                         \
    size_t i = cur;                                           \
    __asm__ volatile("" : "+r"(i));                           \
    peer_eval(S + i * ss, U + i * su, P, out);                \
    __asm__ volatile("" : : "r"(out) : "memory");             \
    cur = (cur + 1) & mask;                                   \
  }

  double t_end = now_ns() + 0.2e9;
  while (now_ns() < t_end) {
    SAMPLE();
  }
  size_t cap = 1 << 16, count = 0;
  double* samples = (double*)malloc(cap * sizeof(double));
  double start = now_ns();
  t_end = start + seconds * 1e9;
  for (;;) {
    double t0 = now_ns();
    SAMPLE();
    double t1 = now_ns();
    if (count == cap) {
      cap *= 2;
      samples = (double*)realloc(samples, cap * sizeof(double));
    }
    samples[count++] = (t1 - t0) / (double)size;
    if (t1 >= t_end && count >= 16) break;
  }
  qsort(samples, count, sizeof(double), cmp_double);
  double median = count % 2 ? samples[count / 2]
                            : 0.5 * (samples[count / 2 - 1] + samples[count / 2]);
  printf("{\"median_ns\": %.3f, \"min_ns\": %.3f, \"max_ns\": %.3f, \"samples\": %zu, "
         "\"sample_size\": %zu, \"calls\": %zu}\n",
         median, samples[0], samples[count - 1], count, size, count * size);
  free(samples);
  return 0;
}
