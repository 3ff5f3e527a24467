"""The numba kernels of :mod:`baselines.kernels` (imported only when a kernel runs: numba
is imported here). Compiled on first call and cached beside this file (numba's
``cache=True``), so later processes load them."""

import numba
import numpy as np

_jit = numba.njit(cache=True, nogil=True)


@_jit
def random_action(rng, mask, s, A):  # _Run.random_action: available[integers(size)]
    n_avail = 0
    for b in range(A):
        n_avail += mask[s, b]
    j = rng.integers(0, n_avail)
    for b in range(A):
        if mask[s, b]:
            if j == 0:
                return b
            j -= 1
    return -1  # not reached: some action is available


@_jit
def masked_max(f, mask, s, A):  # values[available].max()
    m = -np.inf
    first = True
    for b in range(A):
        if mask[s, b] and (first or f[b] > m):
            m = f[b]
            first = False
    return m


@_jit
def choose(rng, f, mask, s, eps, A):  # _Run.epsilon_greedy over the available actions
    if rng.random() < eps:
        return random_action(rng, mask, s, A)
    m = masked_max(f, mask, s, A)
    ties = 0
    for b in range(A):
        if mask[s, b] and f[b] == m:
            ties += 1
    j = 0 if ties == 1 else rng.integers(0, ties)  # one tie: no draw
    for b in range(A):
        if mask[s, b] and f[b] == m:
            if j == 0:
                return b
            j -= 1
    return -1  # not reached: some action is available


@_jit
def values(Q, N, s, kappa, out):  # what the choice maximises: Q, or f(Q, N)
    A = Q.shape[1]
    for b in range(A):
        out[b] = Q[s, b] if kappa < 0 else Q[s, b] + kappa / (1.0 + N[s, b])
    return out


@_jit
def successor(cdf, s, a, u):  # searchsorted(cdf[s, a], u, "right")
    K = cdf.shape[2]
    k = 0
    while k < K - 1 and cdf[s, a, k] <= u:
        k += 1
    return k


@_jit
def env_step(cdf, nxt, rew, terminal, s, a, u):  # TabularEnv.step on its tables
    k = successor(cdf, s, a, u)
    t = nxt[s, a, k]
    return t, rew[s, a, k], terminal[t]


@_jit
def eps_at(eps0, eps1, decay_steps, t):  # _Schedule.eps(t)
    return eps0 + min(1.0, t / decay_steps) * (eps1 - eps0)


@_jit
def td_control(
    sarsa, cdf, nxt, rew, terminal, mask, init_cdf, init_states, max_steps, gamma,
    alpha, alpha_decay, eps0, eps1, decay_steps, kappa, budget, stop, rng, env_rng,
    Q, N, st,
):  # fmt: skip
    A = Q.shape[1]
    f = np.empty(A)
    s, a, elapsed, t_total, episodes = st[1], st[2], st[3], st[4], st[5]
    needs_reset = st[0] == 1
    while t_total < stop:
        if needs_reset:
            i = np.searchsorted(init_cdf, env_rng.random(), side="right")
            s = init_states[i]
            elapsed = 0
            needs_reset = False
            if sarsa:
                eps = eps_at(eps0, eps1, decay_steps, t_total)
                a = choose(rng, values(Q, N, s, -1.0, f), mask, s, eps, A)
        if not sarsa:
            eps = eps_at(eps0, eps1, decay_steps, t_total)
            a = choose(rng, values(Q, N, s, kappa, f), mask, s, eps, A)
        t, r, term = env_step(cdf, nxt, rew, terminal, s, a, env_rng.random())
        elapsed += 1
        N[s, a] += 1
        t_total += 1
        trunc = (max_steps > 0 and elapsed >= max_steps) or t_total >= budget
        if term or trunc:
            episodes += 1
        if sarsa:
            eps = eps_at(eps0, eps1, decay_steps, t_total)
            a_next = choose(rng, values(Q, N, t, -1.0, f), mask, t, eps, A)
            target = r if term else r + gamma * Q[t, a_next]
        elif term:
            target = r
        else:
            target = r + gamma * masked_max(values(Q, N, t, kappa, f), mask, t, A)
        Q[s, a] += alpha / (1.0 + alpha_decay * (N[s, a] - 1)) * (target - Q[s, a])
        if term or trunc:
            needs_reset = True
        else:
            s = t
            if sarsa:
                a = a_next
    st[0], st[1], st[2], st[3], st[4], st[5] = needs_reset, s, a, elapsed, t_total, episodes


@_jit
def mc_control(
    es, cdf, nxt, rew, terminal, mask, init_cdf, init_states, starts, max_steps, gamma,
    epsilon, first_visit, tail_mode, missing, budget, stop, rng, env_rng, Q, counts, visits,
    ep_s, ep_a, ep_r, first, st,
):  # fmt: skip
    """Monte Carlo control (mc_control): episodes in ``ep_*``, backed up when they end.
    ``st``: phase (0 start an episode, 1 in one, 2 ended: back it up), s, a, elapsed, steps,
    episodes, episode length, whether it was cut short (truncated, not terminated), the
    first episode's start (ES; −1: none), whether the run is over. Returns after the step
    that reaches ``stop`` (before that episode's backup, as the single learner reports)."""
    A = Q.shape[1]
    f = np.empty(A)
    phase, s, a, elapsed, t_total, episodes, n, cut, given = (
        st[0], st[1], st[2], st[3], st[4], st[5], st[6], st[7], st[8]
    )  # fmt: skip
    while True:
        if phase == 2:  # _mc_backup(Q, counts, pairs, rewards, ..., average=False)
            usable = n
            if cut:
                if tail_mode == 1:  # γ = 1: no truncated return is usable
                    usable = 0
                elif tail_mode == 2:  # 0 < γ < 1
                    usable = max(0, n - missing + 1)
            for i in range(n):
                if first[ep_s[i], ep_a[i]] < 0:
                    first[ep_s[i], ep_a[i]] = i
            G = 0.0
            for i in range(n - 1, -1, -1):
                G = gamma * G + ep_r[i]
                x, y = ep_s[i], ep_a[i]
                if i < usable and (not first_visit or first[x, y] == i):
                    counts[x, y] += 1
                    Q[x, y] += (G - Q[x, y]) / counts[x, y]
            for i in range(n):
                first[ep_s[i], ep_a[i]] = -1
            phase = 0
        if phase == 0:
            if t_total >= budget:
                st[9] = 1
                break
            if es:
                if given >= 0:
                    s = given
                    given = -1
                else:
                    s = starts[rng.integers(0, starts.size)]
                a = random_action(rng, mask, s, A)
            else:
                i = np.searchsorted(init_cdf, env_rng.random(), side="right")
                s = init_states[i]
                a = choose(rng, values(Q, visits, s, -1.0, f), mask, s, epsilon, A)
            elapsed = 0
            n = 0
            phase = 1
        t, r, term = env_step(cdf, nxt, rew, terminal, s, a, env_rng.random())
        elapsed += 1
        visits[s, a] += 1
        t_total += 1
        trunc = (max_steps > 0 and elapsed >= max_steps) or t_total >= budget
        ep_s[n], ep_a[n], ep_r[n] = s, a, r
        n += 1
        if term or trunc:
            episodes += 1
            phase = 2
            cut = trunc and not term
        else:
            s = t
            a = choose(rng, values(Q, visits, s, -1.0, f), mask, s, epsilon, A)
        if t_total >= stop:
            break
    st[0], st[1], st[2], st[3], st[4], st[5], st[6], st[7], st[8] = (
        phase, s, a, elapsed, t_total, episodes, n, cut, given
    )  # fmt: skip
