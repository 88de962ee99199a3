#!/usr/bin/env python3
"""Turns a model trained with the reference implementation into a file lidarcast reads.

LibTorch's C++ unpickler cannot rebuild Python objects such as the OrderedDict inside a
torch.save(model.state_dict()) file or the optimizer and callback states of a Lightning .ckpt.
This script (Debian's python3-torch) loads either, keeps the tensors of the model, strips the
Lightning "model." prefix and saves a plain dict {name: tensor}. Then:

  lidarcast-model import --state_dict OUT --network default --out model.lcm

Usage: convert_checkpoint.py IN OUT
"""
import argparse
import sys

try:
    import torch
except ImportError:
    sys.exit("convert_checkpoint.py needs PyTorch (Debian: apt install python3-torch)")


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("input", help="state dict (.pt/.pth) or Lightning checkpoint (.ckpt)")
    parser.add_argument("output", help="plain state dict for lidarcast-model import")
    args = parser.parse_args()
    # weights_only: a checkpoint from elsewhere must not run code while it is unpickled.
    try:
        data = torch.load(args.input, map_location="cpu", weights_only=True)
    except TypeError:  # PyTorch before 1.13 has no weights_only
        sys.exit("convert_checkpoint.py needs PyTorch 1.13 or newer (torch.load weights_only)")
    if isinstance(data, dict) and "state_dict" in data:
        data = data["state_dict"]
    if not isinstance(data, dict):
        sys.exit(f"{args.input}: expected a state dict or a Lightning checkpoint, got {type(data).__name__}")
    out = {}
    for name, value in data.items():
        if not torch.is_tensor(value):
            continue
        out[name[len("model."):] if name.startswith("model.") else name] = value.detach().cpu().contiguous()
    if not out:
        sys.exit(f"{args.input}: no tensors found")
    torch.save(out, args.output)
    print(f"{args.output}: {len(out)} tensors, {sum(v.numel() for k, v in out.items() if 'running' not in k and 'num_batches' not in k)} values in parameters")


if __name__ == "__main__":
    main()
