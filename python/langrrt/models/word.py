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
#: (RelationWord).
RELATIONS = ("none", "centroid", "peak")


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
        in_bias, out_bias = self.inputs.bias, self.out.bias
        assert in_bias is not None and out_bias is not None  # (for TorchScript: convolutions with biases)
        bias = in_bias.unsqueeze(1)
        hb = self.from_hidden.bias if h is None else nn.functional.linear(h, self.from_hidden.weight, self.from_hidden.bias)
        z = projected[:, :self.att] + (bias[:self.att] + hb.unsqueeze(-1))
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
    from the child's place to the cell and its length, through a learned projection, added to the
    attention's pre-activation. What it reads of a child is computed from the child's map alone.
    Python only for now (the export refuses it: the C++ guide's loops do not compute it yet)."""

    def __init__(self, arity: int, sees_scene: bool = True, relation: str = "centroid"):
        super().__init__(arity, sees_scene)
        if relation not in RELATIONS[1:]:
            raise ValueError(f"relation: expected one of {', '.join(RELATIONS[1:])}, not {relation!r}")
        self.relation = relation  #: RELATIONS: the child's place it measures from
        #: per child, the (dx, dy, length) of each cell from the child's place -> the attention
        self.where = nn.Linear(3, ATTENTION * arity, bias=False)
        #: the cells' places in units of the grid's half-width
        self.register_buffer("places", CELL_OFFSETS / float(CELL_OFFSETS[:, 0].abs().max()), persistent=False)
        if relation == "peak":
            self.log_temperature = nn.Parameter(torch.tensor(1.3862944))  # T = 4, the peak head's start

    def where_term(self, child_logmaps: List[Tensor]) -> Tensor:
        """The relation inputs' part of the attention (B, A, G*G)."""
        out = torch.zeros(())
        for i in range(self.arity):
            lm = child_logmaps[i]
            w = torch.softmax(lm * self.log_temperature.exp(), 1) if self.relation == "peak" else lm.exp()
            d = self.places.unsqueeze(0) - (w @ self.places).unsqueeze(1)  # (B, G*G, 2)
            r = torch.cat([d, d.norm(dim=2, keepdim=True)], 2)  # (B, G*G, 3)
            out = out + torch.matmul(self.where.weight[self.att * i:self.att * (i + 1)], r.transpose(1, 2))
        return out

    def attend(self, projected: Tensor, child_logmaps: List[Tensor], h: Optional[Tensor]) -> Tensor:
        # (the scene's own rows enter the pre-activation as a sum: the relation term joins them)
        a = self.att
        return super().attend(torch.cat([projected[:, :a] + self.where_term(child_logmaps), projected[:, a:]], 1),
                              child_logmaps, h)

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
