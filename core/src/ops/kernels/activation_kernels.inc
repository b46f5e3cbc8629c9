// GELU and exp over arrays, 16 lanes at a time (vec::GeluF / vec::ExpF: the
// same bits as float_math.h's GeluF / ExpF per element). Part of a kernel set.

void GeluInPlace(float* x, int n) {
  int i = 0;
  for (; i + 16 <= n; i += 16) {
    vec::F16 v;
    __builtin_memcpy(&v, x + i, sizeof v);
    v = vec::GeluF(v);
    __builtin_memcpy(x + i, &v, sizeof v);
  }
  for (; i < n; ++i) x[i] = GeluF(x[i]);
}

void ExpInPlace(float* x, int n) {
  int i = 0;
  for (; i + 16 <= n; i += 16) {
    vec::F16 v;
    __builtin_memcpy(&v, x + i, sizeof v);
    v = vec::ExpF(v);
    __builtin_memcpy(x + i, &v, sizeof v);
  }
  for (; i < n; ++i) x[i] = ExpF(x[i]);
}
