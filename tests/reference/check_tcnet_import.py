#!/usr/bin/env python3
"""Import of models trained with the reference implementation, end to end: the test-only
PyTorch TCNet (tcnet_reference.py) with random weights is saved as a state dict and as a
checkpoint laid out as Lightning saves one (floats in the hyper-parameters, optimizer and scheduler
state, callbacks, an AttributeDict), converted by tools/convert_checkpoint.py, imported by
lidarcast-model, and lidarcast's prediction must equal PyTorch's (relative 1e-5). Checkpoints that
would run code while unpickled are refused with the global named, and the code does not run.

Exit 0: equal; 1: different; 77: PyTorch or NumPy missing (ctest counts it as skipped).
"""
import argparse
import os
import pickle
import subprocess
import sys
import tempfile

try:
    import numpy as np
    import torch  # noqa: F401
except ImportError:
    print("PyTorch or NumPy is not installed: skipping")
    sys.exit(77)

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))


class RunsCode:
    def __init__(self, command):
        self.command = command

    def __reduce__(self):
        return (os.system, (self.command,))


def run(*cmd):
    return subprocess.run(cmd, check=True, capture_output=True, text=True).stdout


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--model_tool", required=True, help="path of lidarcast-model")
    args = parser.parse_args()
    failures = 0
    with tempfile.TemporaryDirectory() as d:
        run(sys.executable, os.path.join(HERE, "tcnet_reference.py"), d)
        expected = np.load(os.path.join(d, "expected.npy"))
        for source in ("state_dict.pt", "lightning.ckpt"):
            plain = os.path.join(d, source + ".plain")
            run(sys.executable, os.path.join(ROOT, "tools", "convert_checkpoint.py"),
                os.path.join(d, source), plain)
            model = os.path.join(d, source + ".lcm")
            run(args.model_tool, "import", "--state_dict", plain, "--network",
                os.path.join(d, "config.json"), "--out", model)
            pred = os.path.join(d, source + ".pred.npy")
            run(args.model_tool, "predict", model, "--input", os.path.join(d, "window.npy"),
                "--out", pred)
            got = np.load(pred)
            rel = float(np.abs(got - expected).max() / np.abs(expected).max())
            ok = got.shape == expected.shape and rel < 1e-5
            failures += 0 if ok else 1
            print(f"{source:16s} shape {got.shape} max relative difference {rel:.2e} {'ok' if ok else 'FAIL'}")
        # An OrderedDict straight from torch.save is refused with directions, not a crash.
        res = subprocess.run([args.model_tool, "import", "--state_dict", os.path.join(d, "state_dict.pt"),
                              "--network", os.path.join(d, "config.json"), "--out", os.path.join(d, "x.lcm")],
                             capture_output=True, text=True)
        refused = res.returncode != 0 and "convert_checkpoint.py" in res.stderr
        failures += 0 if refused else 1
        print(f"unconverted OrderedDict refused with directions: {'ok' if refused else 'FAIL'}")
        # The smallest checkpoint with a float (Debian 12's torch.load(weights_only=True) refused it).
        small = os.path.join(d, "small.ckpt")
        torch.save({"state_dict": {"model.w": torch.zeros(2)}, "hyper_parameters": {"lr": 0.001}}, small)
        res = subprocess.run([sys.executable, os.path.join(ROOT, "tools", "convert_checkpoint.py"),
                              small, os.path.join(d, "small.plain")], capture_output=True, text=True)
        converted = res.returncode == 0 and list(torch.load(os.path.join(d, "small.plain"))) == ["w"]
        failures += 0 if converted else 1
        print(f"checkpoint with a float converts: {'ok' if converted else 'FAIL ' + res.stderr}")
        # Checkpoints whose unpickling would run code (os.system through __reduce__), as a bare
        # pickle and inside torch.save's zip beside real tensors: refused, the global named, the
        # code never run.
        for kind in ("pickle", "torch.save"):
            marker = os.path.join(d, "code-ran")
            evil = os.path.join(d, "evil.ckpt")
            payload = RunsCode(f"touch {marker}")
            if kind == "pickle":
                with open(evil, "wb") as f:
                    pickle.dump(payload, f)
            else:
                torch.save({"state_dict": {"model.w": torch.zeros(2)},
                            "hyper_parameters": {"lr": 0.001, "cfg": payload}}, evil)
            res = subprocess.run([sys.executable, os.path.join(ROOT, "tools", "convert_checkpoint.py"),
                                  evil, os.path.join(d, "evil.plain")], capture_output=True, text=True)
            named = f"{os.system.__module__}.system" in res.stderr
            safe = res.returncode != 0 and named and not os.path.exists(marker)
            failures += 0 if safe else 1
            print(f"{kind} that runs code on load refused, global named, code not run: "
                  f"{'ok' if safe else 'FAIL ' + res.stderr}")
    return 0 if failures == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
