"""Cue networks A, M, I (sections 3.2-3.4) and the target network O (section 3.5).

Sub-network X in {A, M, I} with input size D (A: 128 CNN embedding, M: 2 velocity,
I: 49 occupancy grid), H = 128, k = 100:
    h_1..h_L = LSTM(x_1..x_L)                      (PyTorch LSTM, one layer)
    g        = relu(W_cand x_cand + b_cand)        (H)
    phi_X(t) = relu(W_fc [h_t ; g] + b_fc)         (k), for every step t <= L
               for A: relu(W_fc [h_t ; g ; x_t*c] + b_fc)  (W_fc is k x (2H+128); x_t*c is the
               elementwise product of the step's own CNN embedding and the candidate's)
    p_match  = softmax(W_cls phi_X(L) + b_cls)[1]  (pretraining head)
Variant subnet="fc" ("FC for all RNNs"): the history, most recent step first and zero
padded to HIST steps, flattened (HIST*D) -> relu(W_hist . + b_hist) = h, a single step.

Target O over the cue set C (e.g. "AMI"), input per step [phi_A(t); phi_M(t); phi_I(t)]:
    target="lstm": q_1..q_L = LSTM(.), q = q_L;  target="fc": q = relu(W_in [..](L) + b_in)
    phi(t,d) = relu(W_fc q + b_fc) (k);  p_match = softmax(W_cls phi + b_cls)[1]
"""
import torch
import torch.nn as nn
import torch.nn.functional as F

from .samples import HIST

CUE_DIM = {"A": 128, "M": 2, "I": 49}
# Cues whose phi FC also sees the elementwise product of the raw step input and the
# candidate input (x_t * c): without it the appearance net sat at chance (loss 0.693,
# AUC 50) for 3 full epochs; a cosine of the same embeddings alone gives AUC 93.
MULT = "A"
# A's inputs are the L2-normalised CNN embeddings times sqrt(128) (unit variance per
# component; raw unit vectors have components ~0.09 and the LSTM barely moved).
A_SCALE = 128 ** 0.5


def cue_inputs(batch, cue, emb):
    """batch: dict of tensors from samples -> (x (N,T,D), cand (N,D))."""
    if cue == "M":
        return batch["vel"], batch["cvel"]
    if cue == "I":
        return batch["grid"], batch["cgrid"]
    app, capp = batch["app"], batch["capp"]
    x = emb[app.clamp(min=0)] * (app >= 0).unsqueeze(-1).float()
    return x * A_SCALE, emb[capp.clamp(min=0)] * A_SCALE


def last_step(x, L):
    """x (N,T,*) -> x[n, L[n]-1]."""
    return x[torch.arange(x.shape[0]), L - 1]


class CueNet(nn.Module):
    def __init__(self, din, H=128, k=100, subnet="lstm", mult=False):
        super().__init__()
        self.din, self.H, self.k, self.subnet, self.mult = din, H, k, subnet, mult
        if subnet == "lstm":
            self.lstm = nn.LSTM(din, H, batch_first=True)
        else:
            self.hist = nn.Linear(HIST * din, H)
        self.cand = nn.Linear(din, H)
        self.fc = nn.Linear(2 * H + (din if mult else 0), k)
        self.cls = nn.Linear(k, 2)

    def phi(self, x, L, c):
        """-> per-step features (N,T,k) and the step index tensor to read the last one."""
        if self.subnet == "lstm":
            h, _ = self.lstm(x)
            Lidx = L
        else:
            n, T, d = x.shape
            # most recent first: position j holds step L-1-j
            j = torch.arange(T).view(1, T)
            src = (L.view(-1, 1) - 1 - j)
            valid = (src >= 0).float().unsqueeze(-1)
            rev = x[torch.arange(n).view(-1, 1), src.clamp(min=0)] * valid
            h = F.relu(self.hist(rev.reshape(n, T * d))).unsqueeze(1)
            Lidx = torch.ones_like(L)
        g = F.relu(self.cand(c)).unsqueeze(1).expand(-1, h.shape[1], -1)
        if self.mult:  # raw per-step similarity features x_t * c (FC variant: most recent step)
            xr = x if self.subnet == "lstm" else last_step(x, L).unsqueeze(1)
            z = torch.cat([h, g, xr * c.unsqueeze(1)], -1)
        else:
            z = torch.cat([h, g], -1)
        return F.relu(self.fc(z)), Lidx

    def forward(self, x, L, c):
        p, Lidx = self.phi(x, L, c)
        return self.cls(last_step(p, Lidx))


class TargetNet(nn.Module):
    def __init__(self, cues="AMI", H=128, k=100, target="lstm", subnet="lstm"):
        super().__init__()
        if subnet == "fc":
            target = "fc"  # a single step is left: O is an FC ("FC for all RNNs", Table 2)
        self.cues, self.target, self.subnet = cues, target, subnet
        self.sub = nn.ModuleDict({c: CueNet(CUE_DIM[c], H, k, subnet, mult=(c in MULT)) for c in cues})
        if target == "lstm":
            self.lstm = nn.LSTM(len(cues) * k, H, batch_first=True)
        else:
            self.fc_in = nn.Linear(len(cues) * k, H)
        self.fc = nn.Linear(H, k)
        self.cls = nn.Linear(k, 2)

    def forward(self, batch, emb, return_phi=False):
        L = batch["L"]
        phis, Lidx = [], None
        for c in self.cues:
            x, cand = cue_inputs(batch, c, emb)
            p, Lidx = self.sub[c].phi(x, L, cand)
            phis.append(p)
        z = torch.cat(phis, -1)
        if self.target == "lstm":
            q, _ = self.lstm(z)
            q = last_step(q, Lidx)
        else:
            q = F.relu(self.fc_in(last_step(z, Lidx)))
        phi = F.relu(self.fc(q))
        out = self.cls(phi)
        return (out, phi, z) if return_phi else out


def tensors_of_cuenet(prefix, m):
    """Weights of a CueNet as (name, array) for the CTW1 file."""
    t = []
    if m.subnet == "lstm":
        t += [(prefix + ".lstm.weight_ih", m.lstm.weight_ih_l0), (prefix + ".lstm.weight_hh", m.lstm.weight_hh_l0),
              (prefix + ".lstm.bias", m.lstm.bias_ih_l0 + m.lstm.bias_hh_l0)]
    else:
        t += [(prefix + ".hist.weight", m.hist.weight), (prefix + ".hist.bias", m.hist.bias)]
    t += [(prefix + ".cand.weight", m.cand.weight), (prefix + ".cand.bias", m.cand.bias),
          (prefix + ".fc.weight", m.fc.weight), (prefix + ".fc.bias", m.fc.bias),
          (prefix + ".cls.weight", m.cls.weight), (prefix + ".cls.bias", m.cls.bias)]
    return [(n, v.detach().cpu().numpy()) for n, v in t]


def tensors_of_target(m):
    t = []
    for c in m.cues:
        t += tensors_of_cuenet(c, m.sub[c])
    if m.target == "lstm":
        t += [("O.lstm.weight_ih", m.lstm.weight_ih_l0), ("O.lstm.weight_hh", m.lstm.weight_hh_l0),
              ("O.lstm.bias", m.lstm.bias_ih_l0 + m.lstm.bias_hh_l0)]
    else:
        t += [("O.fc_in.weight", m.fc_in.weight), ("O.fc_in.bias", m.fc_in.bias)]
    t += [("O.fc.weight", m.fc.weight), ("O.fc.bias", m.fc.bias), ("O.cls.weight", m.cls.weight),
          ("O.cls.bias", m.cls.bias)]
    return [(n, v.detach().cpu().numpy() if torch.is_tensor(v) else v) for n, v in t]
