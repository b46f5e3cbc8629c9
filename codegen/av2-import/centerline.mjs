// Lane centerlines as Argoverse 2 computes them (av2-api's
// av2.geometry.interpolate.compute_midpoint_line with interp_arc), written
// again here so that the results are the same float64 values that numpy gives.
//
// The numpy details that decide the last bit:
//  - np.linalg.norm(np.diff(p, axis=0), axis=1): per chord sqrt((dx*dx + dy*dy) + dz*dz),
//    products and sums rounded one by one (no fused multiply-add, as in JavaScript);
//  - np.sum(chordlen): numpy's pairwise summation (pairwiseSum below);
//  - np.cumsum: plain running sum;
//  - np.linspace(0, 1, t): i * (1 / (t - 1)) for i < t - 1, then exactly 1;
//  - np.digitize(x, cumarc): the number of cumarc entries <= x (bins non-decreasing).
//
// Degenerate boundaries, for which av2 returns NaN points (or, for a single point,
// a centerline of another length), are refused with a CenterlineError.

export class CenterlineError extends Error {}

// numpy's pairwise summation of float64 (numpy/core/src/umath/loops_utils.h.src,
// DOUBLE_pairwise_sum with PW_BLOCKSIZE 128), as np.add.reduce applies it to a
// contiguous 1-d array: identity 0.0 plus the pairwise sum of all elements.
export function pairwiseSum(a, start = 0, n = a.length - start) {
  if (n < 8) {
    let res = 0.0
    for (let i = 0; i < n; i++) res += a[start + i]
    return res
  }
  if (n <= 128) {
    const r = new Float64Array(8)
    for (let j = 0; j < 8; j++) r[j] = a[start + j]
    let i = 8
    for (; i < n - (n % 8); i += 8) {
      for (let j = 0; j < 8; j++) r[j] += a[start + i + j]
    }
    let res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
    for (; i < n; i++) res += a[start + i]
    return res
  }
  let n2 = Math.floor(n / 2)
  n2 -= n2 % 8
  return pairwiseSum(a, start, n2) + pairwiseSum(a, start + n2, n - n2)
}

// np.linspace(0, 1, t)
export function linspace01(t) {
  const y = new Float64Array(t)
  if (t === 1) return y
  const step = 1.0 / (t - 1)
  for (let i = 0; i < t; i++) y[i] = i * step + 0.0
  y[t - 1] = 1.0
  return y
}

// av2 interp_arc(t, points) for points of shape [n][3] (arrays of 3 numbers).
// Returns [t][3]. Throws CenterlineError where av2 would divide by zero.
export function interpArc(t, points, what = 'polyline') {
  const n = points.length
  if (n < 2) {
    throw new CenterlineError(`${what} has ${n} point(s); at least 2 are needed ` +
      '(av2 uses its single-point "pivot arc" rule here, which this format does not support)')
  }
  const dim = points[0].length
  const chord = new Float64Array(n - 1)
  for (let i = 0; i < n - 1; i++) {
    let s = 0.0
    for (let d = 0; d < dim; d++) {
      const dd = points[i + 1][d] - points[i][d]
      s += dd * dd
    }
    chord[i] = Math.sqrt(s)
  }
  const total = pairwiseSum(chord)
  if (!(total > 0) || !Number.isFinite(total)) {
    throw new CenterlineError(`${what} has zero (or non-finite) length ${total}`)
  }
  if (chord[0] === 0) {
    throw new CenterlineError(`${what} starts with a zero-length segment (duplicate first point); ` +
      'av2 would return a NaN first point')
  }
  if (chord[n - 2] === 0) {
    throw new CenterlineError(`${what} ends with a zero-length segment (duplicate last point); ` +
      'av2 would return a NaN last point')
  }
  for (let i = 0; i < n - 1; i++) chord[i] = chord[i] / total
  const cumarc = new Float64Array(n)
  let acc = 0.0
  for (let i = 0; i < n - 1; i++) {
    acc = i === 0 ? chord[0] : acc + chord[i]
    cumarc[i + 1] = acc
  }
  const eq = linspace01(t)
  const out = []
  for (let k = 0; k < t; k++) {
    const x = eq[k]
    // np.digitize(x, cumarc) == searchsorted(cumarc, x, side='right')
    let lo = 0
    let hi = n
    while (lo < hi) {
      const mid = (lo + hi) >> 1
      if (cumarc[mid] <= x) lo = mid + 1
      else hi = mid
    }
    let bin = lo
    if (bin <= 0 || x <= 0) bin = 1
    if (bin >= n || x >= 1) bin = n - 1
    const s = (x - cumarc[bin - 1]) / chord[bin - 1]
    const a = points[bin - 1]
    const b = points[bin]
    const p = new Array(dim)
    for (let d = 0; d < dim; d++) p[d] = a[d] + (b[d] - a[d]) * s
    out.push(p)
  }
  return out
}

// av2 compute_midpoint_line(left, right, num_interp_pts) -> [num][dim]
export function computeMidpointLine(left, right, num = 20, what = 'lane') {
  if (left.length === 0 || right.length === 0) {
    throw new CenterlineError(`${what}: empty lane boundary`)
  }
  const dim = left[0].length
  if ((dim !== 2 && dim !== 3) || right[0].length !== dim) {
    throw new CenterlineError(`${what}: boundaries must both be 2-d or both 3-d`)
  }
  const l = interpArc(num, left, `${what} left boundary`)
  const r = interpArc(num, right, `${what} right boundary`)
  const c = []
  for (let k = 0; k < num; k++) {
    const p = new Array(dim)
    for (let d = 0; d < dim; d++) {
      p[d] = (l[k][d] + r[k][d]) / 2.0
      if (!Number.isFinite(p[d])) {
        throw new CenterlineError(`${what}: centerline point ${k} is not finite`)
      }
    }
    c.push(p)
  }
  return c
}
