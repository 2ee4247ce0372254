"""Make authors_layout.pth: a checkpoint in the authors' PyTorch layout (DataParallel "module."
names, Conv1d kernels (out, in, 1), unused T-net tensors, num_batches_tracked), holding the
weights of `metahandles.init_model(seed=7, control_points=12, handles=4)`. The import test
checks that importing it gives exactly that model, without needing torch.

    PYTHONPATH=rust/python/python python tests/data/models/make_checkpoint.py   # needs torch, safetensors
"""
import pathlib
import tempfile

import torch
from safetensors.numpy import load_file

import metahandles as mh

HERE = pathlib.Path(__file__).parent


def main():
    m = mh.init_model(seed=7, control_points=12, handles=4)
    with tempfile.TemporaryDirectory() as d:
        ref = pathlib.Path(d) / "ref.safetensors"
        m.save(ref)
        tensors = load_file(ref)
    state = {}
    for k, v in sorted(tensors.items()):
        t = torch.from_numpy(v.copy())
        if k.endswith(".weight") and v.ndim == 2:
            t = t.unsqueeze(2)
        state["module." + k] = t
    state["module.pointnet.stn.conv1.weight"] = torch.zeros(64, 3, 1)
    state["module.pointnet.bn1.num_batches_tracked"] = torch.tensor(5)
    torch.save({"epoch": 15, "model_state_dict": state}, HERE / "authors_layout.pth")


if __name__ == "__main__":
    main()
