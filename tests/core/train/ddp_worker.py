"""Run by ``torchrun --nproc-per-node 2`` from test_ddp.py: a few DDP smoke steps, then dump this rank's params."""

import dataclasses
import os
import sys
from pathlib import Path

import torch
from safetensors.torch import save_file

from c2g_core.hand import default_hand
from c2g_core.networks.contact_cvae import ContactCVAE
from c2g_core.train.presets import CONTACT_PRESETS
from c2g_core.train.synthetic import SyntheticGraspDataset
from c2g_core.train.trainer import Trainer

out = Path(sys.argv[1])
torch.set_num_threads(1)
cfg = CONTACT_PRESETS["smoke"][1]
trainer_cfg = dataclasses.replace(cfg.trainer, max_steps=3, epochs=10, device="cpu")
cfg = dataclasses.replace(cfg, out=out / "run", trainer=trainer_cfg)
hand = default_hand()
data = SyntheticGraspDataset(hand, 8, 128, ("mug",), 0)
torch.manual_seed(int(os.environ["RANK"]))  # different initial weights per rank: DDP must broadcast rank 0's
trainer = Trainer(cfg, ContactCVAE(cfg.model), data, None)
trainer.train()
state = {k: v.contiguous() for k, v in trainer.model.state_dict().items()}
save_file(state, str(out / f"rank{os.environ['RANK']}.safetensors"))
torch.distributed.destroy_process_group()
