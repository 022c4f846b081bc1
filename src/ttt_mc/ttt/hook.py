"""The TTT-MC trainer hook: every K policy iterations, masked-reconstruction steps on the encoder only.

It follows TorchRL's ``TrainerHookBase`` contract, so it can be registered on a ``torchrl.trainers.Trainer``
(``hook.register(trainer)``) or called by hand from any loop (``hook()`` once per policy iteration, after the PPO
update). It reads uint8 images from the ``pixels`` key of the replay buffer that holds the batch just collected.
"""

from __future__ import annotations

from collections.abc import Callable

import torch
from torchrl.data import ReplayBuffer
from torchrl.trainers import TrainerHookBase

from ttt_mc.models.mae import MaskedAutoencoderViT, normalize_pixels
from ttt_mc.models.precision import encoder_autocast

OPTIMIZERS = ("sgd", "adam", "adamw")


def make_ttt_optimizer(name: str, parameters, lr: float) -> torch.optim.Optimizer:
    """The TTT optimizer; SGD uses momentum 0.9 and Adam(W) betas (0.9, 0.95), as TTT-MAE does."""
    if name == "sgd":
        return torch.optim.SGD(parameters, lr=lr, momentum=0.9)
    if name == "adam":
        return torch.optim.Adam(parameters, lr=lr, betas=(0.9, 0.95))
    if name == "adamw":
        return torch.optim.AdamW(parameters, lr=lr, betas=(0.9, 0.95), weight_decay=0.0)
    raise ValueError(f"unknown TTT optimizer {name!r}; expected one of {OPTIMIZERS}")


class TTTHook(TrainerHookBase):
    """Test-time training of ``mae.encoder`` on the replay buffer's pixels, every ``every_k`` iterations.

    The decoder and mask token are frozen (``requires_grad=False``); only the encoder is in the optimizer. The
    encoder object is the one the rollout policy uses, so the update reaches the next collection directly;
    ``on_update`` (e.g. ``collector.update_policy_weights_``) covers collectors that hold a copy.
    """

    def __init__(
        self,
        mae: MaskedAutoencoderViT,
        replay_buffer: ReplayBuffer,
        *,
        every_k: int = 20,
        steps: int = 10,
        batch_size: int = 64,
        mask_ratio: float = 0.75,
        optimizer: str = "sgd",
        lr: float = 1e-3,
        pixel_key: str = "pixels",
        autocast: bool = True,
        on_update: Callable[[], object] | None = None,
    ) -> None:
        for name, value in (("every_k", every_k), ("steps", steps), ("batch_size", batch_size)):
            if int(value) <= 0:
                raise ValueError(f"TTT {name} must be a positive integer, got {value!r}")
        if not 0.0 < mask_ratio < 1.0:
            raise ValueError(f"TTT mask_ratio must be in (0, 1), got {mask_ratio!r}")
        if lr <= 0:
            raise ValueError(f"TTT lr must be positive, got {lr!r}")
        self.mae = mae
        self.replay_buffer = replay_buffer
        self.every_k, self.steps, self.batch_size = int(every_k), int(steps), int(batch_size)
        self.mask_ratio = float(mask_ratio)
        self.pixel_key = pixel_key
        self.autocast = autocast
        self.on_update = on_update
        for parameter in mae.decoder_parameters():
            parameter.requires_grad_(False)
        trainable = [p for p in mae.encoder.parameters() if p.requires_grad]
        self.optimizer = make_ttt_optimizer(optimizer, trainable, lr)
        self.generator = torch.Generator().manual_seed(0)
        self.iteration = 0
        self.updates = 0
        self.last_loss: float | None = None

    def __call__(self) -> None:
        """Count one policy iteration; adapt the encoder on every ``every_k``-th."""
        self.iteration += 1
        if self.iteration % self.every_k == 0:
            self.last_loss = self.adapt()
            if self.on_update is not None:
                self.on_update()

    def sample_pixels(self) -> torch.Tensor:
        """A random batch of stored frames, read from the storage (the PPO sampler's state is left alone)."""
        size = len(self.replay_buffer)
        if size == 0:
            raise RuntimeError("TTT hook: the replay buffer is empty; extend it with the collected batch first")
        index = torch.randint(size, (min(self.batch_size, size),), generator=self.generator)
        return self.replay_buffer[index][self.pixel_key]

    def adapt(self) -> float:
        """Run ``steps`` gradient steps of masked reconstruction; return the mean loss."""
        self.mae.train()
        total = 0.0
        for _ in range(self.steps):
            images = normalize_pixels(self.sample_pixels())
            with encoder_autocast(images.device, enabled=self.autocast):
                loss, _, _ = self.mae(images, mask_ratio=self.mask_ratio)
            if not torch.isfinite(loss):
                raise FloatingPointError(f"TTT reconstruction loss is {loss.item()} at update {self.updates}")
            self.optimizer.zero_grad(set_to_none=True)
            loss.float().backward()
            self.optimizer.step()
            total += loss.item()
        self.updates += 1
        return total / self.steps

    def log(self, batch=None) -> dict | None:
        """``post_steps_log`` stage: the last reconstruction loss, once one exists."""
        if self.last_loss is None:
            return None
        return {"ttt_loss": self.last_loss, "log_pbar": True}

    def state_dict(self) -> dict:
        return {
            "optimizer": self.optimizer.state_dict(),
            "iteration": self.iteration,
            "updates": self.updates,
            "last_loss": self.last_loss,
            "generator": self.generator.get_state(),
        }

    def load_state_dict(self, state_dict: dict) -> None:
        self.optimizer.load_state_dict(state_dict["optimizer"])
        self.iteration = state_dict["iteration"]
        self.updates = state_dict["updates"]
        self.last_loss = state_dict["last_loss"]
        self.generator.set_state(state_dict["generator"])

    def register(self, trainer, name: str = "ttt") -> None:
        """Attach to a TorchRL ``Trainer``: adapt on ``post_steps``, log on ``post_steps_log``."""
        trainer.register_op("post_steps", self)
        trainer.register_op("post_steps_log", self.log)
        trainer.register_module(name, self)
