// The C++ guide's per-node arithmetic in plain loops (DESIGN §6): a tree node runs its clause's
// words' maps, the features pooled under them, the words' GRU cells and the proposal head, each a
// few thousand multiply-adds; through libtorch each op costs more in dispatch than in arithmetic.
// Every sum runs in a fixed order, written so that the compiler vectorises it at the baseline
// x86-64 flags (SSE2, no FMA): the same bits from a build on every x86-64 CPU, though not libtorch's
// (its kernels sum in other orders), so the answers agree with the PyTorch network to float
// rounding (tests/python/test_torchscript.py checks them against the Python guide on every node).
#pragma once

#include <cstdint>
#include <vector>

namespace langrrt::kernels {

/// A weight matrix (out, in) kept transposed (in, out): each output's sum runs over the inputs in
/// order while the loop over outputs vectorises.
struct Affine {
  int in = 0, out = 0;
  std::vector<float> wt;    ///< (in, out)
  std::vector<float> bias;  ///< (out), zeros where the layer has none
  /// From a row-major (out, in) weight and its bias (null: none).
  Affine(const float* weight, const float* bias, int out, int in);
  Affine() = default;
  /// y = bias + W x; y holds `out` floats.
  void apply(const float* x, float* y) const;
};

/// sum_i a[i] b[i], in eight interleaved partial sums (a fixed order that vectorises).
float dot(const float* a, const float* b, int n);
/// out[r] = dot(a, rows[r], n) for r < m, the same bits as dot, a read once for every four rows.
void dots(const float* a, const float* const* rows, int m, int n, float* out);
/// exp of each of x[0..n), in place (Cephes' expf polynomial, within 2 ulp of std::exp on
/// [-87.3, 88.3]; x is clamped to that range).
void expInPlace(float* x, int n);
/// max of x[0..n).
float maxOf(const float* x, int n);

/// One word's map at one node (models.word.SoftWord.attend_one): `base` (A, cells) its folded
/// projection (biases in), `extra` (A, cells) a relation word's relation term (null: none), `hw`
/// (A) the hidden state's term, per child its projection (A, cells), its map (cells,
/// probabilities) and (the first child's) log-map; `out_w` (A) the output layer. Writes the
/// log-map and the map (cells each); `tmp` holds `cells` floats of scratch.
void wordMap(const float* base, const float* extra, const float* hw, int attention, int cells, int arity,
             const float* const* kids, const float* const* kid_maps, const float* first_kid_logmap, const float* out_w,
             float* logmap, float* map, float* tmp);

/// What a relation word reads of one child (models.word.RelationWord.relation_inputs), on a
/// grid x grid of cells whose places (px, py) are in units of the grid's half-width: the child's
/// place `at` (its map's centroid, or a peak word's soft peak), then per cell the offset from it
/// and its length, and for each of `near` Gaussians (rows of `kernel`, `taps` long, centred) the
/// child's map blurred along the rows then the columns (zero outside the grid) over its maximum.
/// Writes (3 + near, cells) into `inputs`; `tmp` holds 2 cells floats of scratch.
void relationInputs(const float* map, const float at[2], const float* px, const float* py, int grid, int near,
                    const float* kernel, int taps, float* inputs, float* tmp);
/// extra (A, cells) += W inputs: `where` (A, k) one child's rows of the relation projection.
void addRelationTerm(const float* where, const float* inputs, int attention, int k, int cells, float* extra);

/// A GRU cell (torch.gru_cell): x (in), h (H) -> h_out (H); `gi`, `gh` hold 3H floats of scratch.
void gruCell(const Affine& ih, const Affine& hh, const float* x, const float* h, float* h_out, float* gi, float* gh);

/// One cell of a 3x3 convolution across cells (padded with zeros) and its relu: the cell's and its
/// eight neighbours' features (row-major from the top left; null outside the grid), each
/// `mix.in / 9` floats -> out (mix.out); `x` holds mix.in floats of scratch.
void mixCell(const Affine& mix, const float* const neighbours[9], float* x, float* out);

/// A layer norm without a learned scale, in place: x[0..n) - its mean, over the root of its
/// variance + eps (models.cnn.normalised's "layer", one cell's channels).
void layerNorm(float* x, int n, float eps);

/// The softmax of `logmap` * t over `cells`, its weighted mean of the cells' places (xs, ys):
/// CentroidHead.peak. `tmp` holds `cells` floats.
void softArgmax(const float* logmap, float t, const float* xs, const float* ys, int cells, float* tmp, float out[2]);

}  // namespace langrrt::kernels
