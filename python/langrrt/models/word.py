"""A word module: one per (lexicon word, arity), the words talking only through attention maps.

The words. A word module is the paper's: an attention network over F weighted by each child's
map plus the word's hidden state, and a GRU fed F pooled under its map. The maps are softmax
distributions over the cells (a child's map enters its parent in log space, so a word starts
from what it modifies and learns what to add). The proposal head reads the root's map through
its centroid in the robot's frame — the direction to the attended place and its distance — and
the root's hidden state: the mean translation is a learned gain (from the hidden state; negative
for leave) times the unit direction to the centroid, plus a residual. The likelihood's gradient
then lands on the attention logits directly.
"""

from __future__ import annotations

import math
from typing import List, Optional

import torch
from torch import Tensor, nn

from .view import ATTENTION, C_F, C_SCENE, CELL_OFFSETS, GRID, HIDDEN

#: What a word with children reads of where each cell lies relative to each child's map (issue 44:
#: a 1x1 attention sees at a cell what is there and how much each child attends to it, not where
#: the child's attention lies, which is what "left of", "near" or "at the bottom of" mean): none;
#: "centroid", the offset (x, y) from the child map's centroid to the cell and its length; "peak",
#: the same from the map's soft peak (a softmax of the log-map at a learned temperature: one
#: place, where a two-peaked map's centroid falls between its peaks). In units of the grid's
#: half-width, through a learned 3 -> A projection per child added to the attention
#: (RelationWord); "centroid-near", the centroid's three and, for each of NEAR_SIGMAS, the child's
#: map blurred by a Gaussian of that width over its own maximum (how much of the child's attention
#: lies near the cell, 1 at every peak: a two-peaked map is near both its peaks, where its centroid
#: is near neither), 5 -> A.
RELATIONS = ("none", "centroid", "peak", "centroid-near")
#: the widths, in cells, of the Gaussians "centroid-near" blurs a child's map with (a cell is 0.4 m;
#: the oracle's "near" is 0.6 m from the landmark's outline)
NEAR_SIGMAS = (1.5, 3.0)


def near_kernel(sigmas=NEAR_SIGMAS) -> Tensor:
    """The 1-D Gaussians of `sigmas` (in cells, out to 3 sigma, each summing to 1), one row each,
    centred in rows of the widest one's length (the narrower ones padded with zeros) -> (K, 2R+1)."""
    r = max(int(math.ceil(3 * s)) for s in sigmas)
    rows = torch.zeros(len(sigmas), 2 * r + 1)
    for k, sigma in enumerate(sigmas):
        rk = int(math.ceil(3 * sigma))
        x = torch.arange(-rk, rk + 1, dtype=torch.float32)
        g = torch.exp(-0.5 * (x / sigma) ** 2)
        rows[k, r - rk:r + rk + 1] = g / g.sum()
    return rows


def nearness(maps: Tensor, kernel: Tensor, grid: int = GRID) -> Tensor:
    """maps (B, G*G) blurred by each row of `kernel` (K, 2R+1) along the rows then the columns
    (zero outside the grid), each blurred map over its maximum -> (B, K, G*G) in [0, 1]."""
    b, k, r = maps.shape[0], kernel.shape[0], (kernel.shape[1] - 1) // 2
    x = maps.view(b, 1, grid, grid)
    x = nn.functional.conv2d(x, kernel.view(k, 1, 1, -1), padding=(0, r))
    x = nn.functional.conv2d(x, kernel.view(k, 1, -1, 1), padding=(r, 0), groups=k).reshape(b, k, grid * grid)
    return x / x.amax(2, keepdim=True).clamp_min(1e-12)


class SoftWord(nn.Module):
    """A word module with a softmax map: an attention network over the scene features, each
    child's map and the word's hidden state; a GRU fed the features pooled under its map. Its
    1x1 convolutions are linear, so their scene part is computed once per (word, arrangement)
    (`project`): conv(F * m) = m * (W F) + b for a child's map m. The robot enters through the
    GRU's input (where the attended place lies in the robot's frame, the proprioception) and so
    through the hidden state, not through the map directly: with the hidden state zero, a map
    depends on the command and the arrangement alone, and is computed once for all the frames
    that share them."""

    def __init__(self, arity: int, sees_scene: bool = True):
        super().__init__()
        self.arity = arity
        self.att = ATTENTION  #: attention channels (an attribute: TorchScript reads no globals)
        self.inputs = nn.Conv2d(C_SCENE, ATTENTION * (1 + arity), 1)  # F itself, then F under each child's map
        # The paper's word with children sees the scene only through what its children attend to:
        # sees_scene=False keeps its F-itself rows at zero (a mask on the projection, not stored
        # weights, so a model's file says nothing of it and every word keeps one layout).
        mask = torch.ones(ATTENTION * (1 + arity), 1)
        self.sees_scene = sees_scene or arity == 0
        if not self.sees_scene:
            mask[:ATTENTION] = 0.0
        self.register_buffer("input_mask", mask, persistent=False)
        self.from_hidden = nn.Linear(HIDDEN, ATTENTION)
        self.out = nn.Conv2d(ATTENTION, 1, 1)
        self.cell = nn.GRUCell(C_F, HIDDEN)
        for name, p in self.cell.named_parameters():
            if "weight_hh" in name:
                for k in range(3):
                    nn.init.orthogonal_(p.data[k * HIDDEN:(k + 1) * HIDDEN])

    @torch.jit.export
    def project(self, scene: Tensor) -> Tensor:
        """scene features (U, C_SCENE, H, W) -> their part of every input convolution (U, A(1+arity), H*W)
        (H, W: the grid, or a window of it)."""
        u, c = scene.shape[0], scene.shape[1]
        w = self.inputs.weight.view(-1, c)
        if not self.sees_scene:  # (a copy changes the GEMM's rounding: words that see the scene keep the weights)
            w = w * self.input_mask
        return torch.matmul(w, scene.reshape(u, c, -1))

    @torch.jit.export
    def attend(self, projected: Tensor, child_logmaps: List[Tensor], h: Optional[Tensor]) -> Tensor:
        """projected (B, A(1+arity), G*G), child log-maps [(B, G*G)], h (B, H) or None (zero)
        -> this word's log-map (B, G*G)."""
        return self.attend_with(projected, child_logmaps, h, None)

    def attend_with(self, projected: Tensor, child_logmaps: List[Tensor], h: Optional[Tensor],
                    extra: Optional[Tensor]) -> Tensor:
        """`attend` with `extra` (B, A, G*G) added to the attention's pre-activation (a
        RelationWord's relation term; None: nothing)."""
        in_bias, out_bias = self.inputs.bias, self.out.bias
        assert in_bias is not None and out_bias is not None  # (for TorchScript: convolutions with biases)
        bias = in_bias.unsqueeze(1)
        hb = self.from_hidden.bias if h is None else nn.functional.linear(h, self.from_hidden.weight, self.from_hidden.bias)
        z = projected[:, :self.att] + (bias[:self.att] + hb.unsqueeze(-1))
        if extra is not None:
            z = z + extra
        for i in range(self.arity):
            lo, hi = self.att * (i + 1), self.att * (i + 2)
            m = child_logmaps[i].exp().unsqueeze(1) * float(projected.shape[-1])
            z = z + m * projected[:, lo:hi] + bias[lo:hi]
        logits = torch.matmul(self.out.weight.view(1, self.att), torch.relu(z)).squeeze(1) + out_bias
        if self.arity > 0:
            logits = logits + child_logmaps[0]
        return torch.log_softmax(logits, 1)

    @torch.jit.export
    def gru(self, x: Tensor, h: Tensor) -> Tensor:
        """The word's GRU cell: pooled input (B, C_F), h (B, H) -> new h."""
        return torch.gru_cell(x, h, self.cell.weight_ih, self.cell.weight_hh, self.cell.bias_ih, self.cell.bias_hh)

    @torch.jit.ignore
    def fold(self, projected: Tensor) -> tuple:
        """One arrangement's projection (A(1+arity), G*G) -> what `attend_one` reads: the F term
        with every constant folded in, each child's term, and the weights it applies. Cached per
        (word, arrangement)."""
        a = ATTENTION
        bias = self.inputs.bias[:, None]
        base = projected[:a] + bias[:a] + self.from_hidden.bias[:, None]
        for i in range(self.arity):
            base = base + bias[a * (i + 1):a * (i + 2)]
        kids = tuple(projected[a * (i + 1):a * (i + 2)] for i in range(self.arity))
        return base, kids, self.out.weight.view(1, a), self.from_hidden.weight, torch.ones(projected.shape[-1])

    @torch.jit.ignore
    def fold_window(self, parent: tuple, scene: Tensor, window) -> tuple:
        """`fold` of an arrangement that differs from its parent's only in a window of cells
        (i0, i1, j0, j1): the parent's folded projection with the window's cells projected afresh."""
        i0, i1, j0, j1 = window
        base, kids, _, _, _ = self.fold(self.project(scene[:, i0:i1 + 1, j0:j1 + 1].contiguous()[None])[0])
        return (paste(parent[0], base, window), tuple(paste(p, k, window) for p, k in zip(parent[1], kids))) + parent[2:]

    @torch.jit.ignore
    def attend_one(self, folded: tuple, child_maps: List[Tensor], child_logmaps: List[Tensor], h: Tensor | None) -> Tensor:
        """`attend` for one node from its folded projection: its children's maps and log-maps
        [(1, G*G)], h (1, H) or None -> (1, G*G). The same map in a third of the operations (the
        output convolution's bias is left out: a softmax does not see a constant)."""
        base, kids, out_w, w_h, ones = folded
        z = base if h is None else torch.addr(base, torch.mv(w_h, h[0]), ones)
        for m, p in zip(child_maps, kids):
            z = torch.addcmul(z, m, p, value=float(m.shape[-1]))
        logits = out_w @ torch.relu(z)
        if self.arity > 0:
            logits = logits + child_logmaps[0]
        return torch.log_softmax(logits, 1)



class RelationWord(SoftWord):
    """SoftWord with the relation inputs (RELATIONS): at every cell, for each child, the offset
    from the child's place to the cell and its length (and for "centroid-near" the child's
    nearness at each of NEAR_SIGMAS), through a learned projection, added to the attention's
    pre-activation. What it reads of a child is computed from the child's map alone. The C++
    guide's loops compute the same (node_kernels: relationTerm)."""

    def __init__(self, arity: int, sees_scene: bool = True, relation: str = "centroid"):
        super().__init__(arity, sees_scene)
        if relation not in RELATIONS[1:]:
            raise ValueError(f"relation: expected one of {', '.join(RELATIONS[1:])}, not {relation!r}")
        self.relation = relation  #: RELATIONS: the child's place it measures from, and what else it reads
        self.near = len(NEAR_SIGMAS) if relation == "centroid-near" else 0  #: nearness inputs per child
        #: per child, the (dx, dy, length) of each cell from the child's place, then its nearness
        #: at each of NEAR_SIGMAS -> the attention
        self.where = nn.Linear(3 + self.near, ATTENTION * arity, bias=False)
        #: the cells' places in units of the grid's half-width
        self.register_buffer("places", CELL_OFFSETS / float(CELL_OFFSETS[:, 0].abs().max()), persistent=False)
        if relation == "peak":
            self.log_temperature = nn.Parameter(torch.tensor(1.3862944))  # T = 4, the peak head's start
        else:  # (unused: a constant outside the state dict)
            self.register_buffer("log_temperature", torch.tensor(0.0), persistent=False)
        #: the Gaussians the nearness blurs a child's map with (near_kernel; none: a row of zeros)
        self.register_buffer("near_kernel", near_kernel() if self.near else torch.zeros(1, 1), persistent=False)

    @torch.jit.export
    def relation_inputs(self, child_logmap: Tensor) -> Tensor:
        """One child's log-map (B, G*G) -> its relation inputs at every cell (B, G*G, 3 + near)."""
        w = torch.softmax(child_logmap * self.log_temperature.exp(), 1) if self.relation == "peak" else child_logmap.exp()
        d = self.places.unsqueeze(0) - (w @ self.places).unsqueeze(1)  # (B, G*G, 2)
        parts = [d, d.norm(2, 2, True)]
        if self.near > 0:
            parts.append(nearness(w, torch.as_tensor(self.near_kernel)).transpose(1, 2))  # (as_tensor: a buffer, typed)
        return torch.cat(parts, 2)

    def where_term(self, child_logmaps: List[Tensor]) -> Tensor:
        """The relation inputs' part of the attention (B, A, G*G)."""
        out = torch.zeros(1)
        for i in range(self.arity):
            r = self.relation_inputs(child_logmaps[i])
            out = out + torch.matmul(self.where.weight[self.att * i:self.att * (i + 1)], r.transpose(1, 2))
        return out

    @torch.jit.export
    def attend(self, projected: Tensor, child_logmaps: List[Tensor], h: Optional[Tensor]) -> Tensor:
        return self.attend_with(projected, child_logmaps, h, self.where_term(child_logmaps))

    @torch.jit.ignore
    def attend_one(self, folded: tuple, child_maps: List[Tensor], child_logmaps: List[Tensor], h: Tensor | None) -> Tensor:
        base, kids, out_w, w_h, ones = folded
        return super().attend_one((base + self.where_term(child_logmaps)[0], kids, out_w, w_h, ones), child_maps,
                                  child_logmaps, h)


def paste(full: Tensor, part: Tensor, window, grid: int = GRID) -> Tensor:
    """A copy of `full` (..., G*G) whose window of cells is `part` (..., h*w)."""
    i0, i1, j0, j1 = window
    out = full.clone()
    out.view(-1, grid, grid)[:, i0:i1 + 1, j0:j1 + 1] = part.reshape(-1, i1 - i0 + 1, j1 - j0 + 1)
    return out
