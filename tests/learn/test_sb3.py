"""SB3 policies saved without pickle: the same weights give the same file, byte for byte."""

from __future__ import annotations

import gymnasium as gym

from navtactic.learn import sb3


def test_the_same_weights_save_to_the_same_bytes(tmp_path):
    """The archive torch writes names its inner folder after the file; saved through a file object, two saves of
    one policy (each to its own temporary file) are the same bytes, so a same-seed rerun can be compared by hash."""
    model = sb3.algorithm_class("PPO")(
        "MlpPolicy",
        gym.make("Pendulum-v1"),
        seed=0,
        device="cpu",
        n_steps=16,
        batch_size=16,
        policy_kwargs={"net_arch": [4]},
    )
    for folder in ("a", "b"):
        (tmp_path / folder).mkdir()
        sb3.save_policy_weights(model.policy, tmp_path / folder)
    assert (tmp_path / "a" / sb3.WEIGHTS).read_bytes() == (tmp_path / "b" / sb3.WEIGHTS).read_bytes()
