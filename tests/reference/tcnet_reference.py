#!/usr/bin/env python3
"""A test-only PyTorch definition of TCNet, written from the paper and REFERENCE.md (module
names as in the reference implementation), used to check that lidarcast loads models trained
with the reference and computes the same outputs.

  tcnet_reference.py OUT_DIR      writes, for a small configuration with random weights:
    state_dict.pt    torch.save(model.state_dict())               (an OrderedDict)
    lightning.ckpt   a checkpoint laid out as PyTorch Lightning saves one: the state dict (an
                     OrderedDict with the "model." prefix), epoch, global_step, loops, callbacks
                     (ModelCheckpoint's scores as tensors), optimizer_states (Adam's, after a
                     step), lr_schedulers (StepLR's), and hyper_parameters as an AttributeDict
                     with nested floats and lists
    window.npy       (P, H, W) ranges with -1 at invalid pixels
    expected.npy     (2, F, H, W): predicted ranges and mask probabilities
    config.json      the configuration in lidarcast's NetworkConfig fields
"""
import collections
import json
import os
import sys

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

CONFIG = {
    "past_frames": 5, "height": 16, "width": 128, "channels": [8, 16, 32], "skip_channels": [16],
    "temporal_kernels": [2, 2], "stride_h": 2, "stride_w": 4, "circular_padding": True,
    "norm": "batch", "norm_groups": 4, "input_xyz": False, "input_intensity": False,
    "mean": [10.839, 0.0, 0.0, 0.0, 0.0], "std": [9.314, 1.0, 1.0, 1.0, 1.0],
    "min_range_m": 1.0, "max_range_m": 85.0, "mask_threshold": 0.5,
}


class CustomConv3d(nn.Module):
    def __init__(self, cin, cout, kernel, stride=(1, 1, 1), padding=(0, 0, 0), bias=True, circular=True):
        super().__init__()
        self.conv = nn.Conv3d(cin, cout, kernel_size=kernel, stride=stride, bias=bias)
        self.padding = padding
        self.circular = circular

    def forward(self, x):
        p = self.padding
        if self.circular:
            x = F.pad(x, (p[2], p[2], 0, 0, 0, 0), mode="circular")
            x = F.pad(x, (0, 0, p[1], p[1], p[0], p[0]), mode="constant")
        else:
            x = F.pad(x, (p[2], p[2], p[1], p[1], p[0], p[0]), mode="constant")
        return self.conv(x)


class Normalization(nn.Module):
    def __init__(self, channels):
        super().__init__()
        self.norm = nn.BatchNorm3d(channels)

    def forward(self, x):
        return self.norm(x)


class DownBlock(nn.Module):
    def __init__(self, cin, cout, t, skip, c):
        super().__init__()
        self.skip = skip
        circ = c["circular_padding"]
        self.conv0 = CustomConv3d(cin, cin, (3, 3, 3), padding=(1, 1, 1), bias=False, circular=circ)
        self.norm0 = Normalization(cin)
        self.conv1 = CustomConv3d(cin, cout, (t, c["stride_h"], c["stride_w"]),
                                  stride=(1, c["stride_h"], c["stride_w"]), bias=False, circular=circ)
        self.norm1 = Normalization(cout)
        self.relu = nn.LeakyReLU()

    def forward(self, x):
        x = self.relu(self.norm0(self.conv0(x)))
        return self.relu(self.norm1(self.conv1(x)))


class UpBlock(nn.Module):
    def __init__(self, cin, cout, t, skip, c):
        super().__init__()
        self.skip = skip
        circ = c["circular_padding"]
        if skip:
            self.conv_skip = CustomConv3d(2 * cin, cin, (3, 3, 3), padding=(1, 1, 1), bias=False, circular=circ)
            self.norm_skip = Normalization(cin)
        self.conv0 = nn.ConvTranspose3d(cin, cin, kernel_size=(t, c["stride_h"], c["stride_w"]),
                                        stride=(1, c["stride_h"], c["stride_w"]), bias=False)
        self.norm0 = Normalization(cin)
        self.conv1 = CustomConv3d(cin, cout, (3, 3, 3), padding=(1, 1, 1), bias=False, circular=circ)
        self.norm1 = Normalization(cout)
        self.relu = nn.LeakyReLU()

    def forward(self, x, skip=None):
        if self.skip:
            x = self.relu(self.norm_skip(self.conv_skip(torch.cat((x, skip), dim=1))))
        x = self.relu(self.norm0(self.conv0(x)))
        return self.relu(self.norm1(self.conv1(x)))


class TCNet(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.c = c
        ch = c["channels"]
        self.input_layer = CustomConv3d(1, ch[0], (1, 1, 1), circular=c["circular_padding"])
        self.DownLayers = nn.ModuleList(
            DownBlock(ch[i], ch[i + 1], c["temporal_kernels"][i], ch[i + 1] in c["skip_channels"], c)
            for i in range(len(ch) - 1))
        self.UpLayers = nn.ModuleList(
            UpBlock(ch[i + 1], ch[i], c["temporal_kernels"][i], ch[i + 1] in c["skip_channels"], c)
            for i in reversed(range(len(ch) - 1)))
        self.output_layer = CustomConv3d(ch[0], 2, (1, 1, 1), circular=c["circular_padding"])
        self.register_buffer("mean", torch.tensor(c["mean"]))
        self.register_buffer("std", torch.tensor(c["std"]))

    def forward(self, past):  # (B, 1, P, H, W)
        valid = past != -1.0
        x = (past - self.mean[None, [0], None, None, None]) / self.std[None, [0], None, None, None]
        x[~valid] = 0.0
        x = self.input_layer(x)
        skips = []
        for layer in self.DownLayers:
            x = layer(x)
            if layer.skip:
                skips.append(x.clone())
        for layer in self.UpLayers:
            x = layer(x, skips.pop()) if layer.skip else layer(x)
        x = self.output_layer(x)
        lo, hi = self.c["min_range_m"], self.c["max_range_m"]
        return lo + torch.sigmoid(x[:, 0]) * (hi - lo), x[:, 1]


def main(out):
    os.makedirs(out, exist_ok=True)
    torch.manual_seed(0)
    model = TCNet(CONFIG)
    with torch.no_grad():
        for name, p in model.named_parameters():
            p.copy_(torch.randn_like(p) * 0.2)
        for name, b in model.named_buffers():
            if name.endswith("running_mean"):
                b.copy_(torch.randn_like(b) * 0.1)
            elif name.endswith("running_var"):
                b.copy_(torch.rand_like(b) + 0.5)
    model.eval()
    c = CONFIG
    window = torch.rand(c["past_frames"], c["height"], c["width"]) * 59 + 1
    window[torch.rand_like(window) < 0.1] = -1.0
    with torch.no_grad():
        rng, logits = model(window[None, None])
    expected = torch.stack([rng[0], torch.sigmoid(logits[0])])
    torch.save(model.state_dict(), os.path.join(out, "state_dict.pt"))
    torch.save(lightning_checkpoint(model), os.path.join(out, "lightning.ckpt"))
    np.save(os.path.join(out, "window.npy"), window.numpy().astype(np.float32))
    np.save(os.path.join(out, "expected.npy"), expected.numpy().astype(np.float32))
    with open(os.path.join(out, "config.json"), "w") as f:
        json.dump(CONFIG, f)
    n = sum(p.numel() for p in model.parameters())
    print(f"reference TCNet: {n} parameters, outputs {tuple(expected.shape)} in {out}")


def lightning_checkpoint(model):
    """What pytorch_lightning's Trainer.save_checkpoint writes (1.x layout), made without it."""
    # Lightning's AttributeDict is a dict subclass; pickled from its own module, so the file names
    # the global pytorch_lightning.utilities.parsing.AttributeDict as a real checkpoint does.
    import types
    module = types.ModuleType("pytorch_lightning.utilities.parsing")

    class AttributeDict(dict):
        pass

    AttributeDict.__module__ = module.__name__
    AttributeDict.__qualname__ = "AttributeDict"
    module.AttributeDict = AttributeDict
    for parent in ("pytorch_lightning", "pytorch_lightning.utilities"):
        sys.modules.setdefault(parent, types.ModuleType(parent))
    sys.modules[module.__name__] = module
    params = [p for p in model.parameters()]
    optimizer = torch.optim.Adam(params, lr=1e-3, weight_decay=1e-4)
    scheduler = torch.optim.lr_scheduler.StepLR(optimizer, step_size=1, gamma=0.99)
    for p in params:
        p.grad = torch.zeros_like(p)
    state = {k: v.clone() for k, v in model.state_dict().items()}
    optimizer.step()  # Adam's moments exist; the weights are unchanged (zero gradients)
    scheduler.step()
    model.load_state_dict(state)
    hyper = AttributeDict(cfg={"MODEL": {"N_PAST_STEPS": CONFIG["past_frames"], "LR": 1e-3,
                                         "BETAS": [0.9, 0.999], "LOSS_WEIGHT_CHAMFER_DISTANCE": 0.0},
                               "DATA": {"HEIGHT": CONFIG["height"], "WIDTH": CONFIG["width"],
                                        "MAX_RANGE": 85.0, "MIN_RANGE": 1.0},
                               "note": "test"})
    return collections.OrderedDict([
        ("epoch", 3),
        ("global_step", 1200),
        ("pytorch-lightning_version", "1.5.10"),
        ("state_dict", collections.OrderedDict(("model." + k, v) for k, v in state.items())),
        ("loops", {"fit_loop": {"state_dict": {}, "epoch_progress": {"total": {"ready": 4, "completed": 3}}}}),
        ("callbacks", {"ModelCheckpoint{'monitor': 'val/loss', 'mode': 'min'}": {
            "monitor": "val/loss", "best_model_score": torch.tensor(0.4321),
            "best_model_path": "/tmp/checkpoints/epoch=3.ckpt", "current_score": torch.tensor(0.5),
            "dirpath": "/tmp/checkpoints", "best_k_models": {"/tmp/checkpoints/epoch=3.ckpt": torch.tensor(0.4321)},
            "kth_best_model_path": "", "kth_value": torch.tensor(float("inf")), "last_model_path": ""}}),
        ("optimizer_states", [optimizer.state_dict()]),
        ("lr_schedulers", [scheduler.state_dict()]),
        ("hparams_name", "kwargs"),
        ("hyper_parameters", hyper),
    ])


if __name__ == "__main__":
    main(sys.argv[1])
