"""The joint view under Gymnasium's own checker, and the vector environment
against Gymnasium's SyncVectorEnv of single environments."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import glide


@pytest.mark.filterwarnings("error")
def test_gymnasium_env_checker_passes_without_warnings():
    env = glide.JointEnv()
    check_env(env, skip_render_check=True)
    check_env(glide.JointEnv(preset="reference", uavs=2, mines=1, targets=3), skip_render_check=True)
    # The paper mission: its observations carry the mission block, within the space's bounds.
    mission = glide.JointEnv(preset="paper-mission")
    check_env(mission, skip_render_check=True)
    assert mission.observation_space.shape == (3 * 4 + 3 * 4 + 12 * 4 + 1,)


def test_invalid_arguments_raise_value_errors_naming_them():
    for kwargs, name in [
        ({"uavs": 0}, "uavs"),
        ({"uavs": 33}, "uavs"),
        ({"targets": 0}, "targets"),
        ({"preset": "moon"}, "preset"),
        ({"fidelity": "exact"}, "fidelity"),
        ({"broadcast_period_steps": 0}, "broadcast_period_steps"),
        ({"max_steps": 0}, "max_steps"),
    ]:
        with pytest.raises(ValueError, match=name):
            glide.JointEnv(**kwargs)
    with pytest.raises(ValueError, match="num_envs"):
        glide.JointVectorEnv(0)
    with pytest.raises(TypeError):
        glide.JointVectorEnv(2).reset(seed=[1, 2])


def test_every_scenario_field_is_a_keyword_named_in_its_errors():
    names = [f[0] for f in glide.SCENARIO_FIELDS]
    assert {"uavs", "threat", "battery_capacity_j", "report_drop_probability",
            "reward_weights.time"} <= set(names)
    assert glide.SCENARIO_PRESETS == ["paper", "reference", "paper-mission"]
    env = glide.JointEnv(preset="paper-mission", threat="sphere", battery_capacity_j=50_000,
                         report_drop_probability=0.3, broadcast_delay_steps=2,
                         reward_weights={"time": 0.5}, length_m=900)
    env.reset(seed=3)
    env.step(np.zeros(env.action_space.shape, np.float32))
    for kwargs, name in [
        ({"threat": "dome"}, "threat"),
        ({"uavs": 2.5}, "uavs"),
        ({"nope": 1}, "nope"),
        ({"reward_weights": {"speed": 1.0}}, "reward_weights.speed"),
        ({"reward_weights": {"time": float("nan")}}, "reward_weights.time"),
        ({"report_drop_probability": 1.5}, "report_drop_probability"),
        ({"report_delay_steps": 5}, "report_delay_steps"),
        ({"hover_power_w": 100.0}, "hover_power_w"),  # the paper preset has no battery
        ({"length_m": 1e39}, "length_m"),
    ]:
        with pytest.raises(ValueError, match=name.replace(".", r"\.")):
            glide.JointEnv(**kwargs)


def test_a_failing_link_changes_the_mission_and_is_deterministic():
    perfect = glide.evaluate("scripted", episodes=3, preset="paper-mission")
    kwargs = dict(preset="paper-mission", report_drop_probability=0.3,
                  broadcast_drop_probability=0.3, report_delay_steps=2, broadcast_delay_steps=2)
    lossy = glide.evaluate("scripted", episodes=3, **kwargs)
    assert lossy == glide.evaluate("scripted", episodes=3, **kwargs)
    assert lossy != perfect


def test_episodes_end_as_documented():
    env = glide.JointEnv(max_steps=7)
    env.reset(seed=5)
    for t in range(7):
        obs, reward, terminated, truncated, info = env.step(np.zeros(12, np.float32))
        assert obs.dtype == np.float32 and np.isfinite(reward)
    assert truncated and not terminated
    assert info["episode_metrics"]["steps"] == 7
    assert env.reset()[1]["layout_seed"] == 6, "a reset without a seed flies the next layout"
    with pytest.raises(ValueError):
        for _ in range(8):
            env.step(np.zeros(12, np.float32))


def test_vector_env_equals_sync_vector_env_of_single_envs():
    n, steps = 3, 50
    kwargs = dict(max_steps=9, uavs=2, mines=2, targets=2)
    ours = glide.JointVectorEnv(n, **kwargs)
    theirs = gym.vector.SyncVectorEnv(
        [lambda: glide.JointEnv(episode_stride=n, **kwargs) for _ in range(n)],
        autoreset_mode=gym.vector.AutoresetMode.NEXT_STEP,
    )
    assert ours.observation_space == theirs.observation_space
    assert ours.action_space == theirs.action_space
    o1, _ = ours.reset(seed=100)
    o2, _ = theirs.reset(seed=100)
    np.testing.assert_array_equal(o1, o2)
    rng = np.random.default_rng(1)
    ends = 0
    for _ in range(steps):
        a = rng.uniform(-1, 1, size=(n, 3 * 2)).astype(np.float32)
        r1 = ours.step(a)
        r2 = theirs.step(a)
        for x, y in zip(r1[:4], r2[:4]):
            np.testing.assert_array_equal(x, y)
        ends += int(np.sum(r1[2] | r1[3]))
    assert ends >= n * 4, "several autoresets per sub-environment"


def test_copy_false_returns_the_internal_buffers():
    v = glide.JointVectorEnv(2, copy=False)
    o, _ = v.reset(seed=0)
    o2 = v.step(np.zeros((2, 12), np.float32))[0]
    assert o2 is o
    w = glide.JointVectorEnv(2)
    p, _ = w.reset(seed=0)
    assert w.step(np.zeros((2, 12), np.float32))[0] is not p


def test_observations_stay_in_the_space_over_long_random_episodes():
    v = glide.JointVectorEnv(16, preset="reference", uavs=6, mines=6, targets=6)
    o, _ = v.reset(seed=7)
    rng = np.random.default_rng(3)
    for _ in range(700):
        assert v.observation_space.contains(o)
        o = v.step(rng.uniform(-1, 1, size=v.action_space.shape).astype(np.float32))[0]


def test_two_threads_stepping_one_vector_env_never_mix_their_actions():
    """Each call's actions reach Rust whole and unchanged while it runs (the
    Rust call releases the GIL): before the lock, one thread got "Already
    borrowed" and the other stepped with a mix of both threads' actions."""
    import threading

    n = 1024
    venv = glide.JointVectorEnv(n)
    venv.reset(seed=5)
    real = venv._m
    calls = []

    class Recorder:
        def __getattr__(self, name):
            return getattr(real, name)

        def step(self, actions, *rest):
            before = actions.copy()
            real.step(actions, *rest)
            calls.append((threading.get_ident(), before, actions.copy()))

    venv._m = Recorder()
    errors = []
    # Read before the threads start: the Rust object is borrowed while one steps.
    width = 3 * real.num_uavs

    def fly(value):
        # float64: copied into the environment's own buffer on every call.
        a = np.full((n, width), value)
        try:
            for _ in range(100):
                venv.step(a)
        except Exception as e:  # noqa: BLE001 - reported below
            errors.append(e)

    threads = [threading.Thread(target=fly, args=(v,)) for v in (0.5, -0.5)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    assert len(calls) == 200
    owner = {}
    for ident, before, after in calls:
        assert np.array_equal(before, after), "the actions changed during the Rust call"
        values = np.unique(before)
        assert len(values) == 1, f"a call stepped with both threads' actions: {values}"
        assert owner.setdefault(ident, values[0]) == values[0]


def test_misuse_is_an_error_not_a_silent_run():
    env = glide.JointEnv()
    n = env.action_space.shape[0]
    with pytest.raises(RuntimeError, match="before reset"):
        env.step(np.zeros(n, dtype=np.float32))
    env.reset(seed=1)
    # Same element count, another shape: refused, not reshaped.
    for shape in [(n // 3, 3), (3, n // 3), (n + 3,)]:
        with pytest.raises(ValueError, match="shape"):
            env.step(np.zeros(shape, dtype=np.float32))
    env.close()
    with pytest.raises(RuntimeError, match="after close"):
        env.step(np.zeros(n, dtype=np.float32))
    with pytest.raises(RuntimeError, match="after close"):
        env.reset(seed=1)

    venv = glide.JointVectorEnv(3)
    shape = venv.action_space.shape
    with pytest.raises(RuntimeError, match="before reset"):
        venv.step(np.zeros(shape, dtype=np.float32))
    venv.reset(seed=1)
    for bad in [(shape[1], shape[0]), (shape[0] * shape[1],)]:
        with pytest.raises(ValueError, match="shape"):
            venv.step(np.zeros(bad))
    venv.close()
    with pytest.raises(RuntimeError, match="after close"):
        venv.step(np.zeros(shape, dtype=np.float32))


def test_policy_act_names_the_observation_length_it_reads(repo_root):
    policy = glide.Policy(repo_root / "docs/results/cglide-5m/policy.glpf")
    with pytest.raises(ValueError, match=f"10 values per observation; the policy reads {policy.obs_dim}"):
        policy.act(np.zeros(10, dtype=np.float32))


def test_mixed_fleets_pad_the_joint_view_and_say_their_counts():
    """The joint env of mixed fleets keeps the largest fleet's spaces; each
    episode's info gives its counts, and its rewards are those of a fixed env
    of those counts on the same layout, the padded actions' tails ignored."""
    from glide import JointEnv

    kw = dict(uavs=5, mines=3, targets=4, max_steps=30)
    env = JointEnv(min_uavs=2, min_mines=0, min_targets=1, **kw)
    rng = np.random.default_rng(2)
    seen = set()
    for seed in range(10):
        obs, info = env.reset(seed=seed)
        assert obs.shape == env.observation_space.shape
        u, m, t = info["counts"]
        seen.add((u, m, t))
        fixed = JointEnv(**{**kw, "uavs": u, "mines": m, "targets": t})
        fixed.reset(seed=seed)
        done = False
        while not done:
            a = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
            obs, r, term, trunc, info = env.step(a)
            _, fr, fterm, ftrunc, _ = fixed.step(a[: 3 * u])
            assert (r, term, trunc) == (fr, fterm, ftrunc)
            assert env.observation_space.contains(obs)
            done = term or trunc
    assert len(seen) >= 4, seen


def test_the_vector_env_says_each_sub_environments_counts():
    env = glide.JointVectorEnv(3, uavs=4, mines=4, targets=4, min_uavs=1, max_steps=20)
    _, infos = env.reset(seed=5)
    assert infos["counts"].shape == (3, 3) and infos["_counts"].all()
    assert (infos["counts"][:, 0] >= 1).all() and (infos["counts"] <= 4).all()
    _, _, _, _, infos = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
    assert infos["counts"].shape == (3, 3)
    fixed = glide.JointVectorEnv(2)
    assert fixed.reset(seed=5)[1] == {}
