"""Undiscounted (γ = 1) control: policy iteration, value iteration and Q-value iteration give
the same answer or the same error, and both agree with a brute-force reference that
enumerates every deterministic policy. The graph checks run before the first sweep."""

import itertools

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from rl_envs import TabularModel
from rl_envs.cli import main
from rl_envs.envs.cliff_room import cliff_room_model
from rl_envs.solvers import (
    ImproperPolicyError,
    UnboundedRewardError,
    optimal_actions,
    policy_evaluation,
    policy_iteration,
    q_value_iteration,
    tabular,
    value_iteration,
)

SOLVERS = (policy_iteration, value_iteration, q_value_iteration)


def chain_model(P, R, terminal, mask=None):
    """A model from dense ``(S, A, S)`` arrays; terminal rows are made absorbing and free."""
    P, R = np.array(P, float), np.array(R, float)
    terminal = np.asarray(terminal, bool)
    P[terminal], R[terminal] = 0.0, 0.0
    P[terminal, :, terminal] = 1.0
    start = ~terminal / (~terminal).sum()  # episodes start only in non-terminal states
    return TabularModel(P=P, R=R, terminal=terminal, initial=start, action_mask=mask)


def cycle_with_exits(up, down, exit_a, exit_b):
    """States a = 0, b = 1, terminal 2. Action 0: a -> b paying ``up``, b -> a paying
    ``down`` (a cycle of average reward (up + down) / 2); action 1: exit, paying ``exit_a``
    from a and ``exit_b`` from b."""
    P = np.zeros((3, 2, 3))
    R = np.zeros_like(P)
    P[0, 0, 1] = P[1, 0, 0] = P[0, 1, 2] = P[1, 1, 2] = 1.0
    R[0, 0, 1], R[1, 0, 0], R[0, 1, 2], R[1, 1, 2] = up, down, exit_a, exit_b
    return chain_model(P, R, [False, False, True])


# ---------------------------------------------------------------------------- reference
def recurrent_classes(P_pi):
    """The closed communicating classes of the chain ``P_pi`` (lists of states)."""
    S = len(P_pi)
    reach = (np.eye(S) + P_pi) > 0
    for _ in range(S):  # transitive closure by repeated squaring
        reach = (reach.astype(int) @ reach.astype(int)) > 0
    classes = []
    for s in range(S):
        members = [t for t in range(S) if reach[s, t]]
        if all(reach[t, s] for t in members) and members not in classes:
            classes.append(members)
    return classes, reach


def stationary(P_C):
    n = len(P_C)
    M = np.vstack([P_C.T - np.eye(n), np.ones(n)])
    return np.linalg.lstsq(M, np.r_[np.zeros(n), 1.0], rcond=None)[0]


def reference(m):
    """``(kind, V)`` by enumerating every deterministic policy of a small dense model.

    A policy's value: a recurrent class of positive gain (average reward) makes the problem
    unbounded; states that reach a class of negative gain are worth -inf; otherwise the value
    is the Cesàro limit of the expected partial sums, h with ``h = r + P h`` and
    ``π_C h = 0`` on every recurrent class (0 on a class whose rewards are all 0). ``kind``:
    "stuck" (no proper policy), "unbounded", "improper" (some policy beats the best proper
    one), or "ok" with ``V`` the best proper values."""
    S = m.n_states
    live = ~m.terminal
    choices = [np.flatnonzero(m.action_mask[s]) if live[s] else [0] for s in range(S)]
    best_proper, best_any, unbounded = np.full(S, -np.inf), np.full(S, -np.inf), False
    for policy in itertools.product(*choices):
        P_pi = m.P[np.arange(S), policy]
        r_pi = np.where(live, m.reward[np.arange(S), policy], 0.0)
        classes, reach = recurrent_classes(P_pi)
        loops = [C for C in classes if live[C].all()]
        if not loops:  # proper: the linear Bellman system on the live states
            v = np.zeros(S)
            v[live] = np.linalg.solve(np.eye(live.sum()) - P_pi[np.ix_(live, live)], r_pi[live])
            best_proper = np.maximum(best_proper, v)
        pis = [stationary(P_pi[np.ix_(C, C)]) for C in classes]
        gains = [pi @ r_pi[C] for pi, C in zip(pis, classes, strict=True)]
        unbounded |= any(g > 1e-9 for g in gains)
        doomed = np.zeros(S, bool)
        for C, g in zip(classes, gains, strict=True):
            if g < -1e-9:
                doomed |= reach[:, C[0]]
        ok = ~doomed  # a closed set: it reaches no class of negative gain
        rows = [np.eye(S)[ok][:, ok] - P_pi[np.ix_(ok, ok)]]
        rhs = [r_pi[ok]]
        for pi, C in zip(pis, classes, strict=True):
            if ok[C].all():
                row = np.zeros(S)
                row[C] = pi
                rows.append(row[ok][None])
                rhs.append([0.0])
        v = np.full(S, -np.inf)
        if ok.any():
            v[ok] = np.linalg.lstsq(np.vstack(rows), np.concatenate(rhs), rcond=None)[0]
        best_any = np.maximum(best_any, v)
    if not np.isfinite(best_proper).all():
        return "stuck", None
    if unbounded:
        return "unbounded", None
    margin = np.max(best_any - best_proper)
    assume(not 1e-9 < abs(margin) < 1e-6)  # no numerically ambiguous near-ties
    return ("improper", None) if margin > 1e-6 else ("ok", best_proper)


EXPECTED = {
    "stuck": (ImproperPolicyError, "no policy reaches a terminal state"),
    "unbounded": (UnboundedRewardError, "the optimum is unbounded"),
    "improper": (ImproperPolicyError, "attained only by never terminating"),
}


@st.composite
def small_mdps(draw):
    """2 to 5 states and up to 3 actions, the last 1 or 2 states terminal. Each
    action stays put, moves to one state, or to one of two with probability 1/2 each (for an
    "on" action, the next state up: usually each state has one, so that most models can
    terminate); rewards per transition in {-2, -1, 0, 1}, 0 most often (free loops and
    zero-cost cycles); some actions masked."""
    S, A = draw(st.integers(2, 5)), draw(st.integers(1, 3))
    n_terminal = draw(st.integers(1, min(2, S - 1)))
    terminal = np.arange(S) >= S - n_terminal
    P, R = np.zeros((S, A, S)), np.zeros((S, A, S))
    state = st.integers(0, S - 1)
    rewards = st.sampled_from([0.0, 0.0, -1.0, 1.0, -1.0, 1.0, -2.0])
    on = [draw(st.sampled_from([*range(A), None])) for _ in range(S)]
    for s, a in itertools.product(range(S), range(A)):
        kind = "on" if on[s] == a else draw(st.sampled_from(["stay", "move", "split", "on"]))
        t1 = s if kind == "stay" else draw(state)
        t2 = draw(state) if kind == "split" else min(s + 1, S - 1) if kind == "on" else t1
        P[s, a, t1] += 0.5
        P[s, a, t2] += 0.5
        R[s, a, t1] = draw(rewards)
        if t2 != t1:
            R[s, a, t2] = draw(rewards)
    mask = np.array(draw(st.lists(st.booleans(), min_size=S * A, max_size=S * A))).reshape(S, A)
    mask[np.arange(S), [a if a is not None else 0 for a in on]] = True
    return chain_model(P, R, terminal, mask)


@st.composite
def cycles_with_exits(draw):
    """A cycle of 2-4 states (action 0, integer rewards that often sum to 0: a loop of zero
    average reward that is not free) and an exit from each state (action 1: to the terminal
    state, or half the time back into the cycle), paying -3..3."""
    k = draw(st.integers(2, 4))
    P, R = np.zeros((k + 1, 2, k + 1)), np.zeros((k + 1, 2, k + 1))
    cycle = [draw(st.integers(-2, 2)) for _ in range(k)]
    if draw(st.booleans()):
        cycle[-1] = -sum(cycle[:-1])
    for s in range(k):
        P[s, 0, (s + 1) % k], R[s, 0, (s + 1) % k] = 1.0, cycle[s]
        back = draw(st.one_of(st.none(), st.integers(0, k - 1)))
        P[s, 1, k] += 1.0 if back is None else 0.5
        if back is not None:
            P[s, 1, back] += 0.5
        R[s, 1] = draw(st.integers(-3, 3))
    return chain_model(P, R, np.arange(k + 1) == k)


def outcome(solver, m):
    try:
        return solver(m, gamma=1.0)
    except (ImproperPolicyError, RuntimeError) as exc:
        return exc


@pytest.mark.slow  # ~8 s: 300 models, each with up to 3^4 policies enumerated
@settings(max_examples=300, deadline=None)
@given(m=st.one_of(small_mdps(), cycles_with_exits()))
def test_solvers_agree_with_brute_force_on_random_undiscounted_mdps(m):
    kind, V = reference(m)
    pi, vi, qvi = (outcome(solver, m) for solver in SOLVERS)
    if kind == "ok":
        for sol in (pi, vi, qvi):
            assert not isinstance(sol, Exception), sol
            np.testing.assert_allclose(sol.V, V, atol=1e-7)
            # the returned policy terminates and attains the optimum
            np.testing.assert_allclose(policy_evaluation(m, sol.policy, gamma=1.0), V, atol=1e-7)
        np.testing.assert_allclose(vi.Q, pi.Q, atol=1e-9)
        np.testing.assert_array_equal(vi.optimal_actions, pi.optimal_actions)
        np.testing.assert_array_equal(vi.policy, pi.policy)
        # Q-value iteration returns its raw iterate, which can still be rising slowly
        # (within 1e-7 here), so its ties are not compared
        np.testing.assert_allclose(qvi.Q, pi.Q, atol=1e-7)
        return
    cls, text = EXPECTED[kind]
    for exc in (pi, vi, qvi):
        assert type(exc) is cls and text in str(exc), (kind, exc)
    assert str(pi) == str(vi)  # the same states, the same numbers


# ---------------------------------------------------------------------------- the findings
def test_a_free_loop_that_beats_the_only_exit_is_the_same_error_from_every_solver():
    # S . R G, no step cost, the red cell costs 1: walking around (or bumping) forever in
    # S and . is worth 0, every way out -1; the honest answer is an error, from every solver
    m = cliff_room_model(["S.RG"], step_reward=0, red_reward=-1)
    messages = set()
    for solver in SOLVERS:
        with pytest.raises(ImproperPolicyError) as info:
            solver(m, gamma=1.0)
        assert type(info.value) is ImproperPolicyError
        messages.add(str(info.value))
    assert len(messages) == 1
    (message,) = messages
    assert "attained only by never terminating from state(s) 0, 1:" in message
    assert "worth 0, more than the best way out (-1)" in message
    # discounted, looping forever is a finite answer (0), better than the way out (-1 from .)
    sol = value_iteration(m, gamma=0.9)
    assert sol.V[0] == 0.0 and sol.Q[1, 1] == pytest.approx(-1.0)


@pytest.mark.parametrize("method", ["pi", "vi"])
def test_rlbasics_solve_says_so_for_both_methods(method):
    # the finding: `rlbasics solve ... --method pi` printed V*(S) = -1 and exited 0
    argv = ["solve", "RLBasics/CliffRoom-v0", "-k", "desc=['S.RG']", "-k", "step_reward=0"]
    argv += ["-k", "red_reward=-1", "--method", method]
    with pytest.raises(SystemExit, match="attained only by never terminating from state"):
        main(argv)


def test_a_paying_loop_is_found_before_any_sweep():
    # a 100 x 100 room paying 0.1 a step: value iteration used to sweep 100,000 times first
    rng = np.random.default_rng(0)
    grid = np.where(rng.random((100, 100)) < 0.1, "R", ".")
    grid[0, 0], grid[-1, -1] = "S", "G"
    room = cliff_room_model(["".join(row) for row in grid], step_reward=0.1, red_reward=-1)
    for model in (room, cycle_with_exits(2.0, -1.0, -5.0, -5.0)):
        for solver in SOLVERS:
            with pytest.raises(UnboundedRewardError, match="the optimum is unbounded"):
                solver(model, gamma=1.0, max_iterations=1)
    with pytest.raises(UnboundedRewardError, match=r"state\(s\) 0, 1 "):
        value_iteration(cycle_with_exits(2.0, -1.0, -5.0, -5.0), gamma=1.0)
    # the same loops discounted: finite values
    assert np.isfinite(value_iteration(room, gamma=0.9).V).all()


def test_free_walls_with_a_paying_exit_have_the_terminating_optimum():
    # RobotRoom without a step cost: bumping into a wall is free, but reaching +1 is worth
    # more, and a cautious policy reaches it with probability 1 from everywhere
    m = gym.make("RLBasics/RobotRoom-v0", step_reward=0).unwrapped.model
    sols = [solver(m, gamma=1.0) for solver in SOLVERS]
    expected = np.where(m.terminal, 0.0, 1.0)
    for sol in sols:
        np.testing.assert_allclose(sol.V, expected, atol=1e-8)
        np.testing.assert_allclose(policy_evaluation(m, sol.policy, gamma=1.0), expected)
        np.testing.assert_array_equal(sol.optimal_actions, sols[0].optimal_actions)


# ---------------------------------------------------------------------------- zero-gain loops
def test_a_zero_gain_loop_with_rewards_is_judged_by_its_cesaro_value():
    # a -> b pays +1, b -> a pays -1: average reward 0, partial sums 1, 0, 1, 0, ... from a
    # (Cesàro value 1/2) and -1, 0, -1, ... from b (-1/2). Exits worth -10: the loop beats them
    bad = cycle_with_exits(1.0, -1.0, -10.0, -10.0)
    for solver in SOLVERS:
        with pytest.raises(ImproperPolicyError, match=r"from state 0 is worth 0\.5, more than"):
            solver(bad, gamma=1.0)
    # exits worth 5: terminating wins (from a: +1 then exit at b, 6)
    good = cycle_with_exits(1.0, -1.0, 5.0, 5.0)
    for solver in SOLVERS:
        np.testing.assert_allclose(solver(good, gamma=1.0).V, [6.0, 5.0, 0.0])


def test_value_iteration_starts_below_the_terminating_optimum():
    # V̂ = (0.7, -0.3): a tie with the loop (a -> b -> exit) in both states, and the loop's
    # Cesàro values (0.5, -0.5) are worse. From V0 = 0 value iteration oscillated between
    # (1, -0.3) and (0.7, 0) forever; from a terminating policy's values it converges
    m = cycle_with_exits(1.0, -1.0, 0.0, -0.3)
    for solver in SOLVERS:
        np.testing.assert_allclose(solver(m, gamma=1.0).V, [0.7, -0.3, 0.0], atol=1e-12)
    # even a start above V̂ is lowered to it
    sol = value_iteration(m, gamma=1.0, V0=[5.0, 5.0, 0.0])
    np.testing.assert_allclose(sol.V, [0.7, -0.3, 0.0], atol=1e-12)


def test_a_free_loop_tied_with_the_exit_is_not_an_error():
    # state 0 loops for free or exits for free: V* = 0 either way, and the policy exits
    P = np.zeros((2, 2, 2))
    P[0, 0, 0] = P[0, 1, 1] = 1.0
    m = chain_model(P, np.zeros_like(P), [False, True])
    for solver in SOLVERS:
        sol = solver(m, gamma=1.0)
        assert sol.V[0] == 0.0 and sol.policy[0] == 1
        assert sol.optimal_actions[0].all()


def test_the_graph_check_is_free_where_every_loop_costs_something(monkeypatch):
    # every lecture room with a step cost: no end-component search, no linear program
    def forbidden(*args, **kwargs):
        raise AssertionError("the end-component search ran")

    monkeypatch.setattr(tabular, "_end_components", forbidden)
    monkeypatch.setattr(tabular, "_loop_lp", forbidden)
    for env_id, kwargs in (("RLBasics/CliffRoom-v0", {}), ("RLBasics/RobotRoom-v0", {})):
        m = gym.make(env_id, **kwargs).unwrapped.model
        for solver in SOLVERS:
            solver(m, gamma=1.0)


def test_end_components_are_the_loops_a_policy_can_keep_to():
    # 0 <-> 1 by action 0; action 1 of state 1 may fall into 2, which only goes to the goal 3
    P = np.zeros((4, 2, 4))
    P[0, :, 1] = 1.0
    P[1, 0, 0] = 1.0
    P[1, 1, [1, 2]] = 0.5
    P[2, :, 3] = 1.0
    m = chain_model(P, np.zeros_like(P), [False, False, False, True])
    keep, comp = tabular._end_components(m, m.action_mask)
    np.testing.assert_array_equal(keep, [[1, 1], [1, 0], [0, 0], [0, 0]])
    assert comp[0] == comp[1] >= 0 and comp[2] == comp[3] == -1
    # the stationary frequencies of the loop {0, 1}: least time in state 1 is 1/2
    cost = np.array([[0.0, 0.0], [1.0, 1.0], [0.0, 0.0], [0.0, 0.0]])
    assert tabular._loop_lp(m, keep, comp, int(comp[0]), cost) == pytest.approx(0.5)
    assert optimal_actions(value_iteration(m, gamma=1.0).Q)[1].all()
