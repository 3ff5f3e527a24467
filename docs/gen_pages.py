"""Pages generated at build time (mkdocs-gen-files): the home page and one per env.

The home page is README.md with its links into ``docs/`` made relative to the site (README
is the front page on GitHub and on the site; its blocks are tested as README's). Each env
page is read off the code, so it cannot drift from it: the env class's docstring (its
gymnasium sections), the keyword arguments of the module's ``*_model`` builder
(``inspect.signature``), the map and its symbols where the env has a ``desc``, and the
exact solution as ``rlbasics solve`` prints it, with its V* picture where the states are
cells of a map (drawn by ``baselines.plots``: the ``docs`` extra installs matplotlib).
"""

from __future__ import annotations

import ast
import contextlib
import inspect
import io
import re
import sys
from pathlib import Path

import gymnasium as gym
import mkdocs_gen_files

import rl_envs  # noqa: F401  (registers RLBasics/*)
from rl_envs.cli import main as rlbasics

#: The symbols of each grid env's ``desc`` (from the env docstrings and rl_envs/envs/grid.py).
SYMBOLS = {
    "GridWorld": {
        ".": "a cell",
        "#": "a wall",
        "A": "special state A: every action jumps to a (+a_reward)",
        "a": "A's destination A′",
        "B": "special state B: every action jumps to b (+b_reward)",
        "b": "B's destination B′",
    },
    "RobotRoom": {
        ".": "a cell",
        "#": "a wall",
        "S": "the start (exactly one)",
        "+": "goal exit (+goal_reward, terminal)",
        "-": "pit exit (pit_reward, terminal)",
    },
    "CliffRoom": {
        ".": "a cell",
        "#": "a wall",
        "S": "the start (exactly one)",
        "G": "a goal (at least one, terminal)",
        "R": "a red cell: entering it costs red_reward",
    },
}


#: The test files that pin each env's published numbers (one file per published table).
PINNED_BY = {
    "GridWorld": ["test_gridworld_fig3_2_3_5.py"],
    "RobotRoom": ["test_robot_room_aima_fig17.py"],
    "CliffRoom": ["test_cliff_room_deck001.py"],
    "RecyclingRobot": ["test_recycling_robot_ex3_3.py"],
    "ThreeStateMDP": ["test_geron_fig18_7_18_8.py", "test_geron_fig18_9.py"],
    "TicTacToe": ["test_tic_tac_toe_deck003.py"],
    "KArmedBandit": ["test_bandits.py", "test_bandit_figures.py"],
    "LinearQuadratic": ["test_lq.py", "test_lq_learners.py"],
}
TESTS = Path(__file__).resolve().parents[1] / "tests"


def pinned(name: str) -> list[str]:
    """A line per test file pinning env ``name``: the file and its docstring's summary."""
    out = []
    for file in PINNED_BY.get(name, []):
        doc = ast.get_docstring(ast.parse((TESTS / file).read_text(encoding="utf-8"))) or ""
        out.append(f"- `tests/{file}`: {' '.join(doc.split(chr(10) * 2)[0].split())}")
    return out


def env_ids() -> list[str]:
    return sorted(
        (i for i in gym.registry if i.startswith("RLBasics/")),
        key=lambda i: list(gym.registry).index(i),
    )


def docstring_markdown(doc: str) -> str:
    """A gymnasium-style docstring as markdown: its sections one level down, reST roles as
    code, and each ``::`` literal block (the indented lines after it) as a fenced block."""
    doc = re.sub(r"^## ", "### ", inspect.cleandoc(doc), flags=re.M)
    doc = re.sub(r":(?:func|data|class|meth|attr|mod):`~?([^`]+)`", r"``\1``", doc)
    out: list[str] = []
    lines = doc.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i]
        i += 1
        if not line.rstrip().endswith("::"):
            out.append(line)
            continue
        out += [line.rstrip()[:-1], "", "```text"]
        block = []
        while i < len(lines) and (not lines[i].strip() or lines[i].startswith("    ")):
            block.append(lines[i][4:])
            i += 1
        text = "\n".join(block).strip("\n")  # the blank lines around the block
        out += [text, "```", ""]
    return "\n".join(out)


def run(argv: list[str]) -> str:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        rlbasics(argv)
    # the solve time changes between builds: keep the page reproducible
    return re.sub(r"[\d.]+ ms$", "… ms", out.getvalue(), flags=re.M)


def page(env_id: str) -> str:
    spec = gym.spec(env_id)
    cls = gym.envs.registration.load_env_creator(spec.entry_point)
    module = sys.modules[cls.__module__]
    name = env_id.split("/")[1].split("-")[0]
    lines = [f"# {env_id}", "", f"*{getattr(cls, 'source', '')}*", ""]
    lines += [f'`gym.make("{env_id}", **kwargs)` — class `{cls.__module__}.{cls.__name__}`']
    if spec.max_episode_steps:
        lines += ["", f"Registered with `max_episode_steps={spec.max_episode_steps}`."]
    lines += ["", docstring_markdown(cls.__doc__ or ""), ""]
    builders = [
        (n, f)
        for n, f in vars(module).items()
        if n.endswith("_model") and inspect.isfunction(f) and f.__module__ == module.__name__
    ]
    if builders:
        lines += ["## The model builder and its keyword arguments", ""]
        for fname, fn in builders:
            lines += [f"`{module.__name__}.{fname}{inspect.signature(fn)}`", ""]
            params = [p for p in inspect.signature(fn).parameters.values()]
            if params:
                lines += ["| kwarg | default |", "|---|---|"]
                for p in params:
                    default = "—" if p.default is p.empty else f"`{p.default!r}`"
                    lines += [f"| `{p.name}` | {default} |"]
                lines += [""]
    env = gym.make(env_id).unwrapped
    layout = getattr(env, "layout", None)
    if layout is not None:
        lines += ["## The map", "", "The default `desc` (row 0 on top):", "", "```text"]
        lines += [*layout.desc, "```", ""]
        if name in SYMBOLS:
            lines += ["| symbol | meaning |", "|---|---|"]
            lines += [f"| `{s}` | {m} |" for s, m in SYMBOLS[name].items()]
            lines += ["", "Your own map: [Your own map](../guides/own-map.md)."]
        lines += [""]
    if hasattr(env, "model"):
        lines += ["## The exact solution", "", f"`rlbasics solve {env_id}` prints:", ""]
        lines += ["```text", run(["solve", env_id]).rstrip(), "```", ""]
        if layout is not None:
            picture = f"{slug(env_id)}-v-star.png"
            draw_v_star(env_id, picture)
            lines += [f"![V* of {env_id} with every optimal action]({picture})", ""]
            lines += [
                "The same V* as a picture (`baselines.plots.exact_values_figure`; "
                "`rlbasics compare` draws it beside what a learner learned).",
                "",
            ]
        else:
            lines += ["(No picture: its states are not cells of a map.)", ""]
    if hasattr(env, "system"):  # the LQ system: the Riccati optimum of its horizon
        from rl_envs.solvers import lq_solve

        sol = lq_solve(env.system, horizon=env.horizon)
        theta1, theta2 = sol.gains[0]
        lines += ["## The exact solution", ""]
        lines += [
            f"`rl_envs.solvers.lq_solve(env.unwrapped.system, horizon={env.horizon})`: the "
            f"optimal expected return J* = {sol.expected_return:.4f}, with the law "
            f"u*_0(x) = {theta1:.4f}·x {theta2:+.4f} at the first step (time-varying gains "
            "`sol.gains`, one row (θ1_t, θ2_t) per step). See [The LQ system](../guides/lq.md).",
            "",
        ]
    if env_id.startswith("RLBasics/KArmedBandit"):  # truth redrawn per task: no one model
        from baselines.bandits import expected_max_reward

        best = expected_max_reward(k=env.k, q_mean=env.q_mean, q_std=env.q_std)
        lines += ["## The exact truth", ""]
        lines += [
            "Each task's q*(a) is on the unwrapped env (`q_star`, `optimal_action`; "
            "`info` has `optimal` and `regret`). The best average reward over tasks, "
            f"E[max_a q*(a)], is {best:.4f} for k = {env.k} "
            "(`baselines.bandits.expected_max_reward`, by numerical integration). See "
            "[The 10-armed testbed](../guides/bandit.md).",
            "",
        ]
    if pinned(name):
        lines += ["## The published numbers it reproduces", "", *pinned(name), ""]
        lines += ["All of them: [What the tests pin](../tests-pin.md).", ""]
    env.close()
    return "\n".join(lines)


def draw_v_star(env_id: str, name: str) -> None:
    """The exact V* picture of ``env_id`` into the build, next to its page."""
    from baselines.plots import exact_values_figure
    from baselines.truth import truth_for

    with mkdocs_gen_files.open(f"envs/{name}", "wb") as f:
        exact_values_figure(truth_for(gym.make(env_id)), f)


def slug(env_id: str) -> str:
    return env_id.split("/")[1].split("-")[0].lower()


def main() -> None:
    """Write the pages into the build (mkdocs-gen-files' virtual files, never docs/)."""
    ids = env_ids()
    for env_id in ids:
        with mkdocs_gen_files.open(f"envs/{slug(env_id)}.md", "w") as f:
            f.write(page(env_id))
    with mkdocs_gen_files.open("envs/index.md", "w") as f:
        f.write("# Environments, one page each\n\nGenerated from the code at build time.\n\n")
        for env_id in ids:
            f.write(f"- [{env_id}]({slug(env_id)}.md)\n")
    with mkdocs_gen_files.open("index.md", "w") as f:
        f.write(home_page(README.read_text(encoding="utf-8")))


README = Path(__file__).resolve().parents[1] / "README.md"


def home_page(readme: str) -> str:
    """README.md with its links into docs/ relative to the site's root."""
    return re.sub(r"\]\(docs/", "](", readme)


if __name__ in ("__main__", "<run_path>"):  # mkdocs-gen-files runs this file by run_path
    main()
