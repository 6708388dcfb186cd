import os
import subprocess
import sys
from pathlib import Path

import torch
from safetensors.torch import load_file


def test_two_gloo_ranks_keep_identical_parameters(tmp_path):
    worker = Path(__file__).with_name("ddp_worker.py")
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(Path(__file__).parents[3])}
    r = subprocess.run(
        [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc-per-node", "2", str(worker),
         str(tmp_path)],
        capture_output=True, text=True, timeout=120, env=env, check=False,
    )  # fmt: skip
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    a, b = load_file(str(tmp_path / "rank0.safetensors")), load_file(str(tmp_path / "rank1.safetensors"))
    params = [k for k in a if "running" not in k and "num_batches" not in k]
    assert params
    for k in params:
        assert torch.equal(a[k], b[k]), k
    assert (tmp_path / "run" / "checkpoints" / "step_00000003.safetensors").is_file()
