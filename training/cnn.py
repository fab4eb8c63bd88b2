"""Appearance feature extractor (paper section 3.2 / 4.3), trained from scratch.

Network "cuenet-s" (about 22 M multiply-adds = 45 MFLOPs at 3x128x64):
    input  : N x 3 x 128 x 64, float32, RGB, raw pixel values 0..255 (normalisation
             (x/255 - mean)/std with ImageNet mean/std is the first op of the graph)
    c1 conv3x3/2  3->16   -> 64x32      c2 conv3x3/2 16->32  -> 32x16
    r3 res(conv3x3 32->32)              c4 conv3x3/2 32->64  -> 16x8
    r5 res(conv3x3 64->64)              c6 conv3x3/2 64->128 -> 8x4
    r7 res(conv3x3 128->128)            global average pool -> 128
    fc 128->128 = feature f (the ONNX output); embedding = f / ||f||_2 (done by the caller)
    every conv is followed by BatchNorm + ReLU; "res" = relu(x + bn(conv(x))).
"cuenet-s2" (pool=2, --cnn-pool 2, models/cuenet-s2/): the same layers on the 2x2 average of
the input (64x32 effective, 5.5 M multiply-adds); the ONNX export folds the average into c1.
Loss: identity softmax (on BN(feature), label smoothing 0.1) + batch-hard triplet
(margin 0.3) on the L2-normalised feature, P x K = 16 x 4 sampling.
"""
import math
import os
import time

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

MEAN = (0.485, 0.456, 0.406)
STD = (0.229, 0.224, 0.225)
EMB = 128


def l2norm(x):
    return x / torch.sqrt((x * x).sum(1, keepdim=True) + 1e-12)


def conv_bn(cin, cout, stride):
    return nn.Sequential(nn.Conv2d(cin, cout, 3, stride, 1, bias=False), nn.BatchNorm2d(cout),
                         nn.ReLU(inplace=True))


class Res(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.conv = nn.Conv2d(c, c, 3, 1, 1, bias=False)
        self.bn = nn.BatchNorm2d(c)

    def forward(self, x):
        return F.relu(x + self.bn(self.conv(x)))


def conv1x1_bn(cin, cout):
    return nn.Sequential(nn.Conv2d(cin, cout, 1, 1, 0, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True))


ARCHS = ("cuenet-s", "cuenet-s2", "cuenet-m")


class CueNet(nn.Module):
    """arch "cuenet-s" (pool 1) as above. "cuenet-s2" (pool 2): the same layers on the 2x2 average
    of the 128x64 input (64x32 effective, 4x fewer multiply-adds); the export folds the average into
    the first conv (6x6 stride 4 pad 2, exact), so the ONNX graph keeps the same ops and input.
    "cuenet-m" (the default since it is distilled): cuenet-s with a second residual block at 16x8
    and at 8x4 and a 1x1 conv 128->256 before the pool (32.6 M multiply-adds, the same ops)."""
    def __init__(self, num_classes=0, emb=EMB, pool=1, arch=None):
        super().__init__()
        arch = arch or ("cuenet-s2" if pool == 2 else "cuenet-s")
        assert arch in ARCHS, arch
        self.arch = arch
        self.input_pool = 2 if arch == "cuenet-s2" else 1
        self.register_buffer("in_scale", torch.tensor([1.0 / (255.0 * s) for s in STD]).view(1, 3, 1, 1))
        self.register_buffer("in_bias", torch.tensor([-m / s for m, s in zip(MEAN, STD)]).view(1, 3, 1, 1))
        if arch == "cuenet-m":
            self.body = nn.Sequential(conv_bn(3, 16, 2), conv_bn(16, 32, 2), Res(32), conv_bn(32, 64, 2),
                                      Res(64), Res(64), conv_bn(64, 128, 2), Res(128), Res(128),
                                      conv1x1_bn(128, 256))
            width = 256
        else:
            self.body = nn.Sequential(conv_bn(3, 16, 2), conv_bn(16, 32, 2), Res(32), conv_bn(32, 64, 2),
                                      Res(64), conv_bn(64, 128, 2), Res(128))
            width = 128
        self.pool = nn.AdaptiveAvgPool2d(1)
        self.fc = nn.Linear(width, emb)
        self.neck = nn.BatchNorm1d(emb)
        self.cls = nn.Linear(emb, num_classes, bias=False) if num_classes else None

    def features(self, x):
        x = x * self.in_scale + self.in_bias
        if self.input_pool > 1:
            x = F.avg_pool2d(x, self.input_pool)
        x = self.pool(self.body(x)).flatten(1)
        return self.fc(x)

    def forward(self, x):
        return l2norm(self.features(x))


def count_macs(model, h=128, w=64):
    macs = []

    def hook(m, i, o):
        if isinstance(m, nn.Conv2d):
            macs.append(o.numel() / o.shape[0] * m.in_channels // m.groups * m.kernel_size[0] * m.kernel_size[1])
        elif isinstance(m, nn.Linear):
            macs.append(m.in_features * m.out_features)
    hs = [m.register_forward_hook(hook) for m in model.modules() if isinstance(m, (nn.Conv2d, nn.Linear)) and m is not model.cls]
    model.eval()
    with torch.no_grad():
        model(torch.zeros(1, 3, h, w))
    for x in hs:
        x.remove()
    return int(sum(macs))


def to_tensor(crops_uint8):
    """(N,H,W,3) uint8 RGB -> (N,3,H,W) float32 0..255."""
    return torch.from_numpy(crops_uint8).permute(0, 3, 1, 2).float()


def augment(x, gen, return_flip=False, colour=False):
    """x: (N,3,H,W) 0..255. Random flip, translation by up to 8x4 px (reflect pad),
    brightness/contrast jitter, random erasing of one rectangle (p=0.3); colour: also a
    per-channel gain of +-15 % and grey images with p = 0.1.
    return_flip: also return the flip mask (N,) bool (the teacher's target is the mirror's)."""
    n, _, h, w = x.shape
    flip = torch.rand(n, generator=gen) < 0.5
    x = torch.where(flip.view(n, 1, 1, 1), x.flip(3), x)
    pad = F.pad(x, (4, 4, 8, 8), mode="reflect")
    out = torch.empty_like(x)
    dy = torch.randint(0, 17, (n,), generator=gen)
    dx = torch.randint(0, 9, (n,), generator=gen)
    for i in range(n):
        out[i] = pad[i, :, dy[i]:dy[i] + h, dx[i]:dx[i] + w]
    a = 0.75 + 0.5 * torch.rand(n, 1, 1, 1, generator=gen)
    b = 20 * (torch.rand(n, 1, 1, 1, generator=gen) - 0.5)
    m = out.mean(dim=(1, 2, 3), keepdim=True)
    out = ((out - m) * a + m + b)
    if colour:  # a camera's colour cast: per-channel gain, and grey with p = 0.1
        out = out * (1 + 0.3 * (torch.rand(n, 3, 1, 1, generator=gen) - 0.5))
        grey = torch.rand(n, generator=gen) < 0.1
        out = torch.where(grey.view(n, 1, 1, 1), out.mean(1, keepdim=True).expand_as(out), out)
    out = out.clamp(0, 255)
    for i in range(n):
        if torch.rand(1, generator=gen).item() < 0.3:
            eh = int(torch.randint(h // 8, h // 2, (1,), generator=gen))
            ew = int(torch.randint(w // 8, w // 2, (1,), generator=gen))
            y0 = int(torch.randint(0, h - eh, (1,), generator=gen))
            x0 = int(torch.randint(0, w - ew, (1,), generator=gen))
            out[i, :, y0:y0 + eh, x0:x0 + ew] = torch.rand(3, 1, 1, generator=gen) * 255
    return (out, flip) if return_flip else out


def batch_hard_triplet(f, y, margin=0.3):
    d = torch.cdist(f, f)
    same = y.view(-1, 1) == y.view(1, -1)
    pos = (d * same.float()).max(1).values
    neg = (d + 1e4 * same.float()).min(1).values
    return F.relu(pos - neg + margin).mean()


def contrastive_01(f, y, cls_head):
    """Paper-style Siamese 0/1 softmax on pairs inside the batch: |f_a - f_b| and
    f_a*f_b -> linear -> 2 classes (used only for the loss comparison)."""
    n = f.shape[0]
    i = torch.arange(n)
    j = torch.roll(i, 1)              # neighbours in the PK batch: mostly positives
    k = torch.roll(i, n // 2)         # half a batch away: other identities
    a = torch.cat([f[i], f[i]]); b = torch.cat([f[j], f[k]])
    lab = torch.cat([(y[i] == y[j]), (y[i] == y[k])]).long()
    logits = cls_head(torch.cat([(a - b).abs(), a * b], 1))
    return F.cross_entropy(logits, lab)


def pk_batches(labels, p, k, rng):
    byid = {}
    for i, l in enumerate(labels):
        byid.setdefault(int(l), []).append(i)
    ids = np.array(sorted(byid))
    rng.shuffle(ids)
    for s in range(0, len(ids) - p + 1, p):
        idx = []
        for l in ids[s:s + p]:
            pool = byid[l]
            idx += list(rng.choice(pool, k, replace=len(pool) < k))
        yield np.array(idx)


def distill_losses(f, proj, t):
    """Knowledge distillation from the teacher's L2-normalised embeddings t (N, Dt):
    feature loss 1 - cos(proj(f), t) (proj: a linear map of the student feature to the teacher's
    space, used only in training) and relation loss, the mean squared difference between the
    batch's cosine-similarity matrices of the student embedding l2norm(f) and of t."""
    fn = l2norm(f)
    feat = (1 - (l2norm(proj(f)) * t).sum(1)).mean()
    rel = ((fn @ fn.t() - t @ t.t()) ** 2).mean()
    return feat, rel


def train(crops, labels, epochs, log, seed=0, loss="softmax+triplet", time_budget=None, p=16, k=4,
          lr=1e-3, val_fn=None, pool=1, init=None, arch=None, teacher=None, w_feat=5.0, w_rel=20.0,
          colour_aug=False):
    """init: a state dict to start from (a second cosine cycle on a finished model, e.g. when the
    first run was cut by its time budget on a busy machine).
    teacher: (N, V, Dt) L2-normalised teacher embeddings of every crop (V = 1), or of the crop and
    its mirror image (V = 2) (training/teacher.py), or None; adds w_feat * feature + w_rel * relation distillation
    (distill_losses) to the identity losses."""
    torch.manual_seed(seed)
    rng = np.random.RandomState(seed)
    gen = torch.Generator().manual_seed(seed)
    ncls = int(labels.max()) + 1
    model = CueNet(ncls, pool=pool, arch=arch)
    if init is not None:
        model.load_state_dict(init)
    pair_head = nn.Linear(2 * EMB, 2) if loss == "siamese01" else None
    proj = nn.Linear(EMB, teacher.shape[2], bias=False) if teacher is not None else None
    params = list(model.parameters()) + (list(pair_head.parameters()) if pair_head else []) + \
        (list(proj.parameters()) if proj is not None else [])
    opt = torch.optim.Adam(params, lr=lr, weight_decay=5e-4)
    steps_per_epoch = len(np.unique(labels)) // p
    total = epochs * steps_per_epoch
    t0 = time.time()

    def progress(s):  # fraction of the schedule: by steps, or by the time budget when that runs out first
        f = s / max(1, total)
        return min(1.0, max(f, (time.time() - t0) / time_budget) if time_budget else f)
    sched = torch.optim.lr_scheduler.LambdaLR(
        opt, lambda s: min(1.0, (s + 1) / 200) * (0.02 + 0.98 * 0.5 * (1 + math.cos(math.pi * progress(s)))))
    hist = []
    step = 0
    for ep in range(epochs):
        model.train()
        tl, n = 0.0, 0
        parts = {}
        for idx in pk_batches(labels, p, k, rng):
            x, flip = augment(to_tensor(crops[idx]), gen, return_flip=True, colour=colour_aug)
            y = torch.from_numpy(labels[idx]).long()
            f = model.features(x)
            fn = l2norm(f)
            if loss == "siamese01":
                l = contrastive_01(fn, y, pair_head)
            else:
                logits = model.cls(model.neck(f))
                l = F.cross_entropy(logits, y, label_smoothing=0.1)
                parts["id"] = parts.get("id", 0.0) + l.item()
                if "triplet" in loss:
                    lt = batch_hard_triplet(fn, y)
                    parts["triplet"] = parts.get("triplet", 0.0) + lt.item()
                    l = l + lt
            if proj is not None:
                t = torch.from_numpy(teacher[idx, np.minimum(flip.long().numpy(), teacher.shape[1] - 1)])
                lf, lr_ = distill_losses(f, proj, t)
                parts["kd_feat"] = parts.get("kd_feat", 0.0) + lf.item()
                parts["kd_rel"] = parts.get("kd_rel", 0.0) + lr_.item()
                l = l + w_feat * lf + w_rel * lr_
            opt.zero_grad()
            l.backward()
            opt.step()
            sched.step()
            step += 1
            tl += l.item(); n += 1
            if time_budget and time.time() - t0 > time_budget:
                break
        rec = {"epoch": ep + 1, "loss": tl / max(1, n), "time": time.time() - t0}
        rec.update({"loss_" + key: v / max(1, n) for key, v in parts.items()})
        if val_fn:
            rec.update(val_fn(model))
        hist.append(rec)
        log("cnn epoch %d %s" % (ep + 1, rec))
        if time_budget and time.time() - t0 > time_budget:
            log("cnn: time budget reached")
            break
    model.eval()
    return model, hist


@torch.no_grad()
def embed(model, crops, bs=256):
    model.eval()
    out = []
    for s in range(0, len(crops), bs):
        out.append(model(to_tensor(crops[s:s + bs])))
    return torch.cat(out).numpy() if out else np.zeros((0, EMB), np.float32)


class ExportWrap(nn.Module):
    """Graph for OpenCV 4.6 cv::dnn: the input normalisation is a constant
    BatchNormalization node (cv::dnn's broadcasting Mul/Add fails for batch > 1), and the
    L2 normalisation is left to the caller (cv::dnn 4.6 cannot import LpNormalization
    and mis-computes ReduceL2 / broadcasting Div): output = raw 128-d feature f,
    embedding = f / sqrt(sum f^2 + 1e-12)."""
    def __init__(self, m):
        super().__init__()
        self.m = m
        self.inbn = nn.BatchNorm2d(3)
        with torch.no_grad():
            self.inbn.running_mean.copy_(torch.tensor(MEAN) * 255.0)
            self.inbn.running_var.copy_((torch.tensor(STD) * 255.0) ** 2 - self.inbn.eps)
        self.body = m.body
        if m.input_pool > 1:  # avg_pool(q) then conv k/s/p == conv (q*k)/(q*s)/(q*p) with weights w/q^2
            q, c1 = m.input_pool, m.body[0][0]
            f = nn.Conv2d(c1.in_channels, c1.out_channels, q * c1.kernel_size[0], q * c1.stride[0],
                          q * c1.padding[0], bias=False)
            with torch.no_grad():
                f.weight.copy_(c1.weight.repeat_interleave(q, 2).repeat_interleave(q, 3) / (q * q))
            self.body = nn.Sequential(nn.Sequential(f, *m.body[0][1:]), *m.body[1:])

    def forward(self, x):
        m = self.m
        x = m.pool(self.body(self.inbn(x))).flatten(1)
        return m.fc(x)


def export_onnx(model, path, batch):
    import onnx
    model.eval()
    w = ExportWrap(model).eval()  # export restores the wrapper's mode afterwards
    x = torch.zeros(batch, 3, 128, 64)
    torch.onnx.export(w, x, path, opset_version=11, input_names=["input"], output_names=["feature"],
                      do_constant_folding=True, training=torch.onnx.TrainingMode.EVAL)
    model.eval()
    m = onnx.load(path)
    onnx.checker.check_model(m)
    return sorted(set(n.op_type for n in m.graph.node))


def onnx_reference_run(path, x):
    """Tiny numpy interpreter for the ops our export uses, to compare with torch
    (onnxruntime is not available). Supports Conv, Relu, Add, Mul, Sub, Div,
    BatchNormalization, GlobalAveragePool, Flatten, Gemm, LpNormalization, Constant."""
    import onnx
    from onnx import numpy_helper
    m = onnx.load(path)
    env = {t.name: numpy_helper.to_array(t) for t in m.graph.initializer}
    env[m.graph.input[0].name] = x
    for nd in m.graph.node:
        a = {at.name: onnx.helper.get_attribute_value(at) for at in nd.attribute}
        ins = [env[i] for i in nd.input if i]
        op = nd.op_type
        if op == "Conv":
            X, W = ins[0], ins[1]
            B = ins[2] if len(ins) > 2 else None
            s = a.get("strides", [1, 1]); p = a.get("pads", [0, 0, 0, 0])
            y = torch.nn.functional.conv2d(torch.from_numpy(X).double(), torch.from_numpy(W).double(),
                                           None if B is None else torch.from_numpy(B).double(),
                                           stride=tuple(s), padding=(p[0], p[1])).numpy()
        elif op == "Identity":
            y = ins[0]
        elif op == "Relu":
            y = np.maximum(ins[0], 0)
        elif op in ("Add", "Mul", "Sub", "Div"):
            y = {"Add": np.add, "Mul": np.multiply, "Sub": np.subtract, "Div": np.divide}[op](ins[0], ins[1])
        elif op == "BatchNormalization":
            X, sc, b, mu, var = ins
            sh = (1, -1) + (1,) * (X.ndim - 2)
            y = (X - mu.reshape(sh)) / np.sqrt(var.reshape(sh) + a.get("epsilon", 1e-5)) * sc.reshape(sh) + b.reshape(sh)
        elif op == "GlobalAveragePool":
            y = ins[0].mean(axis=(2, 3), keepdims=True)
        elif op == "Flatten":
            y = ins[0].reshape(ins[0].shape[0], -1)
        elif op == "Gemm":
            A, Bm = ins[0], ins[1]
            if a.get("transB", 0):
                Bm = Bm.T
            y = A @ Bm + (ins[2] if len(ins) > 2 else 0)
        elif op == "LpNormalization":
            y = ins[0] / np.sqrt((ins[0] ** 2).sum(axis=a.get("axis", -1), keepdims=True))
        elif op == "Constant":
            y = numpy_helper.to_array(a["value"])
        else:
            raise RuntimeError("op %s not in reference interpreter" % op)
        env[nd.output[0]] = np.asarray(y, dtype=np.float64)
    return env[m.graph.output[0].name].astype(np.float32)
