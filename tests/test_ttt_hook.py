"""The TTT hook: cadence, what it updates, what it leaves alone, its checkpoint state and its contract."""

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from ttt_mc.models import build_mae
from ttt_mc.ttt import TTTHook


def tiny_mae():
    torch.manual_seed(0)
    size = {"depth": 2, "embed_dim": 32, "num_heads": 2, "decoder_embed_dim": 16, "decoder_num_heads": 2}
    return build_mae("vit_tiny", img_size=32, **size)


def pixel_buffer(n=16, size=32):
    buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(n), batch_size=n)
    pixels = torch.randint(0, 256, (n, 3, size, size), dtype=torch.uint8)
    buffer.extend(TensorDict({"pixels": pixels, "proprio": torch.zeros(n, 4)}, [n]))
    return buffer


def snapshot(params):
    return [p.detach().clone() for p in params]


def changed(before, params):
    return [not torch.equal(b, p.detach()) for b, p in zip(before, params, strict=True)]


def test_adapts_encoder_only_every_k_iterations():
    mae = tiny_mae()
    hook = TTTHook(mae, pixel_buffer(), every_k=3, steps=2, batch_size=8, lr=1e-2, optimizer="adam")
    encoder_before = snapshot(mae.encoder.parameters())
    decoder_before = snapshot(mae.decoder_parameters())

    hook()
    hook()
    assert not any(changed(encoder_before, mae.encoder.parameters())), "adapted before the K-th iteration"
    assert hook.last_loss is None and hook.log() is None

    hook()
    assert hook.updates == 1 and hook.last_loss > 0
    assert hook.log()["ttt_loss"] == hook.last_loss
    trainable = [p.requires_grad for p in mae.encoder.parameters()]
    moved = changed(encoder_before, mae.encoder.parameters())
    assert all(m for m, t in zip(moved, trainable, strict=True) if t), "every trainable encoder tensor moves"
    assert not any(changed(decoder_before, mae.decoder_parameters())), "decoder and mask token stay frozen"
    assert all(not p.requires_grad for p in mae.decoder_parameters())


def test_reconstruction_loss_falls_on_the_buffer_images():
    mae = tiny_mae()
    buffer = pixel_buffer()
    hook = TTTHook(mae, buffer, every_k=1, steps=5, batch_size=16, lr=1e-3, optimizer="adam")
    first = hook.adapt()
    for _ in range(6):
        last = hook.adapt()
    assert last < first


def test_on_update_called_after_each_adaptation():
    calls = []
    hook = TTTHook(tiny_mae(), pixel_buffer(), every_k=2, steps=1, batch_size=4, on_update=lambda: calls.append(1))
    for _ in range(5):
        hook()
    assert len(calls) == 2


def test_state_dict_round_trip_resumes_the_cadence():
    hook = TTTHook(tiny_mae(), pixel_buffer(), every_k=2, steps=1, batch_size=4)
    for _ in range(2):
        hook()
    other = TTTHook(tiny_mae(), pixel_buffer(), every_k=2, steps=1, batch_size=4)
    other.load_state_dict(hook.state_dict())
    assert (other.iteration, other.updates, other.last_loss) == (2, 1, hook.last_loss)
    assert other.optimizer.state_dict()["state"].keys() == hook.optimizer.state_dict()["state"].keys()


def test_registers_on_a_torchrl_trainer_contract():
    registered = {}

    class RecordingTrainer:
        def register_op(self, stage, op):
            registered.setdefault(stage, []).append(op)

        def register_module(self, name, module):
            registered["module"] = (name, module)

    hook = TTTHook(tiny_mae(), pixel_buffer(), every_k=1, steps=1, batch_size=4)
    hook.register(RecordingTrainer())
    assert registered["post_steps"] == [hook]
    assert registered["post_steps_log"] == [hook.log]
    assert registered["module"] == ("ttt", hook)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"every_k": 0}, "every_k"),
        ({"steps": -1}, "steps"),
        ({"batch_size": 0}, "batch_size"),
        ({"mask_ratio": 1.0}, "mask_ratio"),
        ({"lr": 0.0}, "lr"),
        ({"optimizer": "lbfgs"}, "lbfgs"),
    ],
)
def test_bad_settings_name_the_value(kwargs, message):
    with pytest.raises(ValueError, match=message):
        TTTHook(tiny_mae(), pixel_buffer(), **kwargs)


def test_empty_buffer_is_a_clear_error():
    empty = TensorDictReplayBuffer(storage=LazyTensorStorage(4), batch_size=4)
    hook = TTTHook(tiny_mae(), empty, every_k=1, steps=1, batch_size=4)
    with pytest.raises(RuntimeError, match="empty"):
        hook()
