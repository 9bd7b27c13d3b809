#include "torchscript/node_kernels.h"

#include <cmath>
#include <cstring>
#include <type_traits>

namespace langrrt::kernels {

namespace {

/// Four floats in one vector register (GCC's vector extension: SSE2 at the baseline flags), and
/// their unaligned load and store.
using v4 = float __attribute__((vector_size(16)));
using v4i = int32_t __attribute__((vector_size(16)));
v4 load(const float* p) {
  v4 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
void store(float* p, v4 v) { std::memcpy(p, &v, sizeof v); }

/// sum of x[0..n) in eight interleaved partial sums.
float sumOf(const float* x, int n) {
  float acc[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  int i = 0;
  for (; i + 8 <= n; i += 8)
    for (int l = 0; l < 8; ++l) acc[l] += x[i + l];
  float s = ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]));
  for (; i < n; ++i) s += x[i];
  return s;
}

}  // namespace

Affine::Affine(const float* weight, const float* b, int out_, int in_) : in(in_), out(out_) {
  wt.resize(static_cast<size_t>(in) * out);
  for (int o = 0; o < out; ++o)
    for (int k = 0; k < in; ++k) wt[static_cast<size_t>(k) * out + o] = weight[static_cast<size_t>(o) * in + k];
  bias.assign(out, 0.0f);
  if (b) std::memcpy(bias.data(), b, sizeof(float) * out);
}

void Affine::apply(const float* x, float* y) const {
  // Sixteen outputs at a time, their sums held in four vector registers across the inputs.
  int o0 = 0;
  for (; o0 + 16 <= out; o0 += 16) {
    v4 a0 = {0, 0, 0, 0}, a1 = a0, a2 = a0, a3 = a0;
    const float* w = wt.data() + o0;
    for (int k = 0; k < in; ++k, w += out) {
      const v4 xk = {x[k], x[k], x[k], x[k]};
      a0 += load(w) * xk;
      a1 += load(w + 4) * xk;
      a2 += load(w + 8) * xk;
      a3 += load(w + 12) * xk;
    }
    a0 += load(&bias[o0]), a1 += load(&bias[o0 + 4]), a2 += load(&bias[o0 + 8]), a3 += load(&bias[o0 + 12]);
    store(y + o0, a0), store(y + o0 + 4, a1), store(y + o0 + 8, a2), store(y + o0 + 12, a3);
  }
  for (; o0 + 4 <= out; o0 += 4) {
    v4 a = {0, 0, 0, 0};
    const float* w = wt.data() + o0;
    for (int k = 0; k < in; ++k, w += out) a += load(w) * v4{x[k], x[k], x[k], x[k]};
    a += load(&bias[o0]);
    store(y + o0, a);
  }
  for (int o = o0; o < out; ++o) {
    float acc = 0.0f;
    for (int k = 0; k < in; ++k) acc += wt[static_cast<size_t>(k) * out + o] * x[k];
    y[o] = acc + bias[o];
  }
}

float dot(const float* a, const float* b, int n) {
  float acc[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  int i = 0;
  for (; i + 8 <= n; i += 8)
    for (int l = 0; l < 8; ++l) acc[l] += a[i + l] * b[i + l];
  float s = ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]));
  for (; i < n; ++i) s += a[i] * b[i];
  return s;
}

void dots(const float* a, const float* const* rows, int m, int n, float* out) {
  // dot's arithmetic, four rows at a time (a read once for them): each row's eight partial sums
  // are two vectors of four, combined as dot combines them.
  int r = 0;
  const int body = n / 8 * 8;
  for (; r + 4 <= m; r += 4) {
    v4 lo[4] = {}, hi[4] = {};
    for (int i = 0; i < body; i += 8) {
      const v4 a0 = load(a + i), a1 = load(a + i + 4);
      for (int k = 0; k < 4; ++k) {
        lo[k] += a0 * load(rows[r + k] + i);
        hi[k] += a1 * load(rows[r + k] + i + 4);
      }
    }
    for (int k = 0; k < 4; ++k) {
      const v4 t = lo[k] + hi[k];
      float s = (t[0] + t[1]) + (t[2] + t[3]);
      for (int i = body; i < n; ++i) s += a[i] * rows[r + k][i];
      out[r + k] = s;
    }
  }
  for (; r < m; ++r) out[r] = dot(a, rows[r], n);
}

float maxOf(const float* x, int n) {
  float acc[8];
  for (int l = 0; l < 8; ++l) acc[l] = -INFINITY;
  int i = 0;
  for (; i + 8 <= n; i += 8)
    for (int l = 0; l < 8; ++l) acc[l] = x[i + l] > acc[l] ? x[i + l] : acc[l];
  float m = acc[0];
  for (int l = 1; l < 8; ++l) m = acc[l] > m ? acc[l] : m;
  for (; i < n; ++i) m = x[i] > m ? x[i] : m;
  return m;
}

namespace {

/// expInPlace's arithmetic on one lane type: a float, or GCC's vector of four (the same IEEE
/// operations lane by lane, so the same bits either way).
template <typename F, typename I>
F expOf(F v) {
  // exp(v) = 2^k exp(r), k = round(v / ln 2) (the 1.5 * 2^23 trick rounds to nearest), r =
  // v - k ln 2 in two parts, exp(r) by Cephes' expf polynomial.
  const F lo = F{} - 87.3f, hi = F{} + 88.3f;
  v = v < lo ? lo : v;
  v = v > hi ? hi : v;
  const F k = (v * 1.44269504088896341f + 12582912.0f) - 12582912.0f;
  F r = v - k * 0.693359375f;
  r = r - k * -2.12194440e-4f;
  F p = F{} + 1.9875691500e-4f;
  p = p * r + 1.3981999507e-3f;
  p = p * r + 8.3334519073e-3f;
  p = p * r + 4.1665795894e-2f;
  p = p * r + 1.6666665459e-1f;
  p = p * r + 5.0000001201e-1f;
  p = p * r * r + r + 1.0f;
  I e;
  if constexpr (std::is_same_v<F, float>)
    e = (static_cast<int32_t>(k) + 127) << 23;
  else
    e = (__builtin_convertvector(k, I) + 127) << 23;
  F scale;
  std::memcpy(&scale, &e, sizeof scale);
  return p * scale;
}

}  // namespace

void expInPlace(float* x, int n) {
  int i = 0;
  for (; i + 4 <= n; i += 4) store(x + i, expOf<v4, v4i>(load(x + i)));
  for (; i < n; ++i) x[i] = expOf<float, int32_t>(x[i]);
}

void wordMap(const float* base, const float* extra, const float* hw, int attention, int cells, int arity,
             const float* const* kids, const float* const* kid_maps, const float* first_kid_logmap, const float* out_w,
             float* logmap, float* map, float* tmp) {
  // The logits are summed over the attention channels into `logmap`, one channel's row at a time
  // (each row's pre-activation: the folded projection, the relation term, the hidden term, each
  // child's map times its projection, as attend_one adds them).
  float* acc = logmap;
  const float scale = static_cast<float>(cells);  // a map's mean is 1/cells: the children's terms in units of it
  for (int c = 0; c < cells; ++c) acc[c] = 0.0f;
  for (int a = 0; a < attention; ++a) {
    const float h = hw[a], w = out_w[a];
    const float* row = base + static_cast<size_t>(a) * cells;
    if (extra) {  // (base + relation term) + hidden, as RelationWord.attend_one adds them
      const float* e = extra + static_cast<size_t>(a) * cells;
      for (int c = 0; c < cells; ++c) tmp[c] = row[c] + e[c];
      row = tmp;
    }
    if (arity == 0) {
      for (int c = 0; c < cells; ++c) {
        const float t = row[c] + h;
        acc[c] += w * (t > 0.0f ? t : 0.0f);
      }
    } else if (arity == 1) {
      const float* k = kids[0] + static_cast<size_t>(a) * cells;
      const float* p = kid_maps[0];
      for (int c = 0; c < cells; ++c) {
        const float t = (row[c] + h) + (p[c] * scale) * k[c];
        acc[c] += w * (t > 0.0f ? t : 0.0f);
      }
    } else {
      for (int c = 0; c < cells; ++c) tmp[c] = row[c] + h;
      for (int i = 0; i < arity; ++i) {
        const float* k = kids[i] + static_cast<size_t>(a) * cells;
        const float* p = kid_maps[i];
        for (int c = 0; c < cells; ++c) tmp[c] += (p[c] * scale) * k[c];
      }
      for (int c = 0; c < cells; ++c) acc[c] += w * (tmp[c] > 0.0f ? tmp[c] : 0.0f);
    }
  }
  if (first_kid_logmap)
    for (int c = 0; c < cells; ++c) acc[c] += first_kid_logmap[c];
  // log-softmax, and the map as exp(logit - max) / sum (one exp a cell).
  const float m = maxOf(acc, cells);
  for (int c = 0; c < cells; ++c) map[c] = acc[c] - m;
  expInPlace(map, cells);
  const float sum = sumOf(map, cells);
  const float shift = m + std::log(sum), inv = 1.0f / sum;
  for (int c = 0; c < cells; ++c) {
    logmap[c] = acc[c] - shift;
    map[c] *= inv;
  }
}

namespace {

/// `in` (grid x grid, row-major) convolved with the centred taps `g` along each row (columns
/// false) or each column, zero outside the grid, into `out`.
void blurAlong(const float* in, float* out, int grid, const float* g, int taps, bool columns) {
  const int r = (taps - 1) / 2, step = columns ? grid : 1;
  for (int i = 0; i < grid; ++i)
    for (int j = 0; j < grid; ++j) {
      const int along = columns ? i : j;
      const float* centre = in + i * grid + j;
      float s = 0.0f;
      for (int t = 0; t < taps; ++t) {
        const int q = along + t - r;
        if (q >= 0 && q < grid) s += g[t] * centre[(t - r) * step];
      }
      out[i * grid + j] = s;
    }
}

}  // namespace

void relationInputs(const float* map, const float at[2], const float* px, const float* py, int grid, int near,
                    const float* kernel, int taps, float* inputs, float* tmp) {
  const int cells = grid * grid;
  float* dx = inputs;
  float* dy = inputs + cells;
  float* len = inputs + 2 * static_cast<size_t>(cells);
  for (int c = 0; c < cells; ++c) {
    dx[c] = px[c] - at[0];
    dy[c] = py[c] - at[1];
    len[c] = std::sqrt(dx[c] * dx[c] + dy[c] * dy[c]);
  }
  for (int k = 0; k < near; ++k) {
    const float* g = kernel + static_cast<size_t>(k) * taps;
    float* out = inputs + static_cast<size_t>(3 + k) * cells;
    blurAlong(map, tmp, grid, g, taps, false);  // along each row (the cell index's last coordinate),
    blurAlong(tmp, out, grid, g, taps, true);   // then along each column
    const float m = maxOf(out, cells), d = m > 1e-12f ? m : 1e-12f;  // (x / max(x).clamp_min(1e-12))
    for (int c = 0; c < cells; ++c) out[c] = out[c] / d;
  }
}

void addRelationTerm(const float* where, const float* inputs, int attention, int k, int cells, float* extra) {
  for (int a = 0; a < attention; ++a) {
    float* e = extra + static_cast<size_t>(a) * cells;
    for (int q = 0; q < k; ++q) {
      const float wq = where[static_cast<size_t>(a) * k + q];
      const float* in = inputs + static_cast<size_t>(q) * cells;
      for (int c = 0; c < cells; ++c) e[c] += wq * in[c];
    }
  }
}

void gruCell(const Affine& ih, const Affine& hh, const float* x, const float* h, float* h_out, float* gi, float* gh) {
  const int H = hh.in;
  ih.apply(x, gi);
  hh.apply(h, gh);
  // r, z = sigmoid(gi + gh) over the first 2H; n = tanh(gi_n + r gh_n) = 1 - 2 / (exp(2x) + 1).
  for (int o = 0; o < 2 * H; ++o) gi[o] = -(gi[o] + gh[o]);
  expInPlace(gi, 2 * H);
  for (int o = 0; o < 2 * H; ++o) gi[o] = 1.0f / (1.0f + gi[o]);
  float* n = gi + 2 * H;
  for (int o = 0; o < H; ++o) n[o] = 2.0f * (n[o] + gi[o] * gh[2 * H + o]);
  expInPlace(n, H);
  for (int o = 0; o < H; ++o) {
    const float t = 1.0f - 2.0f / (n[o] + 1.0f);
    h_out[o] = t + gi[H + o] * (h[o] - t);
  }
}

void mixCell(const Affine& mix, const float* const neighbours[9], float* x, float* out) {
  const int cin = mix.in / 9;
  for (int k = 0; k < 9; ++k) {
    const float* f = neighbours[k];
    for (int ci = 0; ci < cin; ++ci) x[ci * 9 + k] = f ? f[ci] : 0.0f;  // the weight's (ci, di, dj) order
  }
  mix.apply(x, out);
  for (int o = 0; o < mix.out; ++o) out[o] = out[o] > 0.0f ? out[o] : 0.0f;
}

void layerNorm(float* x, int n, float eps) {
  float mean = 0.0f;
  for (int i = 0; i < n; ++i) mean += x[i];
  mean /= static_cast<float>(n);
  float var = 0.0f;
  for (int i = 0; i < n; ++i) {
    x[i] -= mean;
    var += x[i] * x[i];
  }
  const float inv = 1.0f / std::sqrt(var / static_cast<float>(n) + eps);
  for (int i = 0; i < n; ++i) x[i] *= inv;
}

void softArgmax(const float* logmap, float t, const float* xs, const float* ys, int cells, float* tmp, float out[2]) {
  for (int c = 0; c < cells; ++c) tmp[c] = logmap[c] * t;
  const float m = maxOf(tmp, cells);
  for (int c = 0; c < cells; ++c) tmp[c] -= m;
  expInPlace(tmp, cells);
  const float inv = 1.0f / sumOf(tmp, cells);
  out[0] = dot(tmp, xs, cells) * inv;
  out[1] = dot(tmp, ys, cells) * inv;
}

}  // namespace langrrt::kernels
