"""The ``human`` render mode: every env prints its text frame to stdout on ``reset`` and
``step`` (no window, no pygame), and ``render()`` returns None in that mode."""

from __future__ import annotations

import gymnasium as gym
import pytest
from gymnasium.utils.env_checker import check_env

from tests.conftest import SPECS

IDS = [spec.id for spec in SPECS]


def _actions(env_id: str, n: int) -> list:
    space = gym.make(env_id).action_space
    space.seed(0)
    return [space.sample() for _ in range(n)]


@pytest.mark.parametrize("env_id", IDS)
def test_human_prints_the_ansi_frame_on_reset_and_step(env_id, capsys):
    assert "human" in gym.make(env_id).metadata["render_modes"]
    human = gym.make(env_id, render_mode="human")
    text = gym.make(env_id, render_mode="ansi")
    capsys.readouterr()
    human.reset(seed=3)
    text.reset(seed=3)
    frame = text.render()
    assert capsys.readouterr().out == frame and frame.strip()
    for action in _actions(env_id, 5):
        _, _, terminated, truncated, _ = human.step(action)
        text.step(action)
        assert capsys.readouterr().out == text.render()
        if terminated or truncated:
            human.reset()
            text.reset()
            assert capsys.readouterr().out == text.render()
    # render() prints the frame once more and returns nothing
    assert human.render() is None
    assert capsys.readouterr().out == text.render()


@pytest.mark.parametrize("env_id", IDS)
def test_checkers_pass_in_human_mode(env_id, capsys):
    env = gym.make(env_id, render_mode="human")
    check_env(env.unwrapped, skip_render_check=False)
    # SB3 is not installed in scripts/test-oldest.sh's venv: skipped there, run here
    sb3_check_env = pytest.importorskip("stable_baselines3.common.env_checker").check_env
    sb3_check_env(env.unwrapped, warn=False, skip_render_check=False)
    assert capsys.readouterr().out  # they reset and step it: frames were printed


def test_a_step_prints_the_room_with_the_agent(capsys):
    env = gym.make("RLBasics/CliffRoom-v0", render_mode="human")
    env.reset(seed=0)
    assert capsys.readouterr().out == "#...\n..R.\n.#R.\nx##G\n"
    env.step(0)  # up, from S
    assert capsys.readouterr().out == "#...\n..R.\nx#R.\nS##G\n"


def test_human_frames_print_nothing_in_other_modes(capsys):
    env = gym.make("RLBasics/GridWorld-v0", render_mode="ansi")
    env.reset(seed=0)
    env.step(0)
    assert capsys.readouterr().out == ""
    quiet = gym.make("RLBasics/GridWorld-v0")
    quiet.reset(seed=0)
    quiet.step(0)
    assert capsys.readouterr().out == ""
