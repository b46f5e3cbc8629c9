// GELU and exp over arrays, 16 lanes at a time (vec::GeluF / vec::ExpF). A
// tail of fewer than 16 elements goes through the same vector form, padded
// with zeros, so every element gets the same operations wherever it sits
// (in the SSE2 set that is float_math.h's GeluF / ExpF bit for bit; the FMA
// sets fuse exp's multiply-adds and use a one-exp GELU, see vec_math.inc).
// Part of a kernel set.

// Op::Apply is the vector form (a type, not a function pointer: nothing
// takes the address of a function with a 64-byte vector parameter).
template <class Op>
void InPlace16(float* x, int n) {
  int i = 0;
  for (; i + 16 <= n; i += 16) {
    vec::F16 v;
    __builtin_memcpy(&v, x + i, sizeof v);
    v = Op::Apply(v);
    __builtin_memcpy(x + i, &v, sizeof v);
  }
  if (i < n) {
    float t[16] = {};
    __builtin_memcpy(t, x + i, sizeof(float) * static_cast<size_t>(n - i));
    vec::F16 v;
    __builtin_memcpy(&v, t, sizeof v);
    v = Op::Apply(v);
    __builtin_memcpy(t, &v, sizeof v);
    __builtin_memcpy(x + i, t, sizeof(float) * static_cast<size_t>(n - i));
  }
}

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpsabi"  // inline-only: no vector crosses a call
#endif
struct Gelu16 {
  static vec::F16 Apply(vec::F16 v) { return vec::GeluF(v); }
};
struct Exp16 {
  static vec::F16 Apply(vec::F16 v) { return vec::ExpF(v); }
};
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

void GeluInPlace(float* x, int n) { InPlace16<Gelu16>(x, n); }

void ExpInPlace(float* x, int n) { InPlace16<Exp16>(x, n); }
