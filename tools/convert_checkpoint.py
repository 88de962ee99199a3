#!/usr/bin/env python3
"""Turns a model trained with the reference implementation into a file lidarcast reads.

LibTorch's C++ unpickler cannot rebuild Python objects such as the OrderedDict inside a
torch.save(model.state_dict()) file or the optimizer and callback states of a Lightning .ckpt.
This script (Debian's python3-torch) loads either, keeps the tensors of the model, strips the
Lightning "model." prefix and saves a plain dict {name: tensor}. Then:

  lidarcast-model import --state_dict OUT --network default --out model.lcm

A checkpoint from elsewhere must not run code while it is unpickled. torch.load(weights_only=True)
would do, but PyTorch 1.13's (Debian 12) refuses every Lightning checkpoint (it does not know the
BINFLOAT opcode that any float in the hyper-parameters or optimizer state uses). So the file is
read with a restricted unpickler of our own, the same on PyTorch 1.13 and 2.x: it rebuilds tensors
and their storages, dicts, lists, tuples, OrderedDict, numbers, strings, bytes and None, reads
Lightning's AttributeDict as a dict, and refuses any other global, naming it. Tensors are rebuilt
from the zip's storages by this script, not by torch's private storage classes.

Usage: convert_checkpoint.py IN OUT
"""
import argparse
import collections
import io
import pickle
import sys
import zipfile

try:
    import torch
except ImportError:
    sys.exit("convert_checkpoint.py needs PyTorch (Debian: apt install python3-torch)")


class AttributeDict(dict):
    """What Lightning's AttributeDict (a dict with attribute access) is read as."""


# Lightning's AttributeDict, wherever a version kept it.
ATTRIBUTE_DICTS = {
    ("pytorch_lightning.utilities.parsing", "AttributeDict"),
    ("lightning.pytorch.utilities.parsing", "AttributeDict"),
    ("lightning_fabric.utilities.data", "AttributeDict"),
    ("lightning.fabric.utilities.data", "AttributeDict"),
}

# What each storage class torch.save names holds.
STORAGE_DTYPES = {
    "FloatStorage": torch.float32, "DoubleStorage": torch.float64, "HalfStorage": torch.float16,
    "BFloat16Storage": torch.bfloat16, "LongStorage": torch.int64, "IntStorage": torch.int32,
    "ShortStorage": torch.int16, "CharStorage": torch.int8, "ByteStorage": torch.uint8,
    "BoolStorage": torch.bool, "ComplexFloatStorage": torch.complex64,
    "ComplexDoubleStorage": torch.complex128, "UntypedStorage": torch.uint8,
}


class RefusedGlobal(pickle.UnpicklingError):
    def __init__(self, module, name):
        super().__init__(f"the checkpoint names the global {module}.{name}, which a checkpoint "
                         "does not need (only tensors, containers, numbers and strings are rebuilt)")
        self.global_name = f"{module}.{name}"


class StorageType:
    def __init__(self, dtype):
        self.dtype = dtype


def _encode(text, encoding="latin1"):
    # Protocol 2 pickles bytes as _codecs.encode(str, "latin1"); no other codec is needed.
    if encoding not in ("latin1", "latin-1"):
        raise RefusedGlobal("_codecs.encode with encoding", encoding)
    return text.encode("latin1")


# Tensors are rebuilt here from the flat tensor persistent_load gives for each storage; these
# stand for torch._utils' functions of the same names (which would want torch's storage classes,
# private and different in every PyTorch version).
def _rebuild_tensor(storage, storage_offset, size, stride, *unused):
    return torch.as_strided(storage, tuple(size), tuple(stride), storage_offset).clone()


def _rebuild_tensor_v3(storage, storage_offset, size, stride, requires_grad, backward_hooks, dtype,
                       *unused):
    return _rebuild_tensor(storage.view(dtype), storage_offset, size, stride)


def _rebuild_parameter(data, *unused):
    return data


def _rebuild_from_type_v2(func, new_type, args, state):
    if new_type not in (torch.Tensor, torch.nn.Parameter):
        raise RefusedGlobal("tensor subclass", getattr(new_type, "__name__", repr(new_type)))
    return func(*args)


REBUILDERS = {
    ("torch._utils", "_rebuild_tensor"): _rebuild_tensor,
    ("torch._utils", "_rebuild_tensor_v2"): _rebuild_tensor,
    ("torch._utils", "_rebuild_tensor_v3"): _rebuild_tensor_v3,
    ("torch._utils", "_rebuild_parameter"): _rebuild_parameter,
    ("torch._utils", "_rebuild_parameter_with_state"): _rebuild_parameter,
    ("torch._tensor", "_rebuild_from_type_v2"): _rebuild_from_type_v2,
    ("torch.tensor", "_rebuild_from_type_v2"): _rebuild_from_type_v2,
    ("torch._tensor", "Tensor"): torch.Tensor,
    ("torch", "Tensor"): torch.Tensor,
    ("torch.nn.parameter", "Parameter"): torch.nn.Parameter,
    ("collections", "OrderedDict"): collections.OrderedDict,
    ("_codecs", "encode"): _encode,
}


def _find_class(module, name):
    if (module, name) in REBUILDERS:
        return REBUILDERS[(module, name)]
    if (module, name) in ATTRIBUTE_DICTS:
        return AttributeDict
    if module in ("torch", "torch.storage") and name in STORAGE_DTYPES:
        return StorageType(STORAGE_DTYPES[name])
    if module == "torch" and isinstance(getattr(torch, name, None), torch.dtype):
        return getattr(torch, name)
    raise RefusedGlobal(module, name)


class RestrictedUnpickler(pickle.Unpickler):
    def __init__(self, file, storage_bytes=None):
        super().__init__(file, encoding="utf-8")
        self.storage_bytes = storage_bytes  # key -> raw bytes of that storage

    def find_class(self, module, name):
        return _find_class(module, name)

    def persistent_load(self, saved_id):
        # ("storage", storage type, key, location, numel) in torch.save's zip format.
        if (not isinstance(saved_id, tuple) or len(saved_id) < 5 or saved_id[0] != "storage"
                or not isinstance(saved_id[1], StorageType) or self.storage_bytes is None):
            raise pickle.UnpicklingError(f"unexpected persistent id {saved_id!r:.80}")
        storage_type, key = saved_id[1], str(saved_id[2])
        data = self.storage_bytes(key)
        if len(data) == 0:
            return torch.empty(0, dtype=storage_type.dtype)
        return torch.frombuffer(bytearray(data), dtype=storage_type.dtype)


def load_checkpoint(path):
    """The checkpoint's contents, rebuilt without running any code it names (torch.save's zip
    format, PyTorch 1.6 and later)."""
    if not zipfile.is_zipfile(path):
        with open(path, "rb") as f:
            RestrictedUnpickler(f).load()  # a bare pickle: refused here if it names a global
        raise pickle.UnpicklingError("not torch.save's zip format (PyTorch 1.6 or later); the "
                                     "legacy format is not read")
    with zipfile.ZipFile(path) as z:
        names = z.namelist()
        pickles = [n for n in names if n.endswith("/data.pkl") and n.count("/") == 1]
        if len(pickles) != 1:
            raise pickle.UnpicklingError("no single <archive>/data.pkl in the zip")
        prefix = pickles[0][:-len("data.pkl")]
        if prefix + "byteorder" in names and z.read(prefix + "byteorder").strip() != b"little":
            raise pickle.UnpicklingError("a big-endian checkpoint is not read")

        def storage_bytes(key):
            name = prefix + "data/" + key
            if name not in names:
                raise pickle.UnpicklingError(f"storage {key} is missing from the zip")
            return z.read(name)

        return RestrictedUnpickler(io.BytesIO(z.read(pickles[0])), storage_bytes).load()


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("input", help="state dict (.pt/.pth) or Lightning checkpoint (.ckpt)")
    parser.add_argument("output", help="plain state dict for lidarcast-model import")
    args = parser.parse_args()
    try:
        data = load_checkpoint(args.input)
    except RefusedGlobal as e:
        sys.exit(f"convert_checkpoint.py: {args.input}: refused: {e}")
    except (pickle.UnpicklingError, RuntimeError, EOFError, ValueError, TypeError, KeyError,
            zipfile.BadZipFile, OSError) as e:
        sys.exit(f"convert_checkpoint.py: {args.input}: not a readable checkpoint: {e}")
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
