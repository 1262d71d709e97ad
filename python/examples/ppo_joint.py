"""PPO on glide's joint (C-GLIDE) view, CleanRL-style: the whole algorithm in one
file, top to bottom, in NumPy alone (no deep-learning framework to install).

A Gaussian policy (an MLP for the mean, a learned log standard deviation per
action) and a value MLP, trained with the clipped surrogate, GAE, advantage
normalization, an entropy bonus and gradient-norm clipping, on
``glide.JointVectorEnv`` with Gymnasium's next-step autoreset: the step after an
episode ends only resets its sub-environment, so it is masked out of the loss,
and a truncated episode bootstraps from the value of its final observation.

    python examples/ppo_joint.py --total-steps 200000 [--uavs 2 --mines 0 --targets 1]
"""

import argparse
import time

import numpy as np

import glide


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--total-steps", type=int, default=200_000, help="environment steps")
    p.add_argument("--num-envs", type=int, default=16)
    p.add_argument("--num-steps", type=int, default=128, help="steps per environment per rollout")
    p.add_argument("--hidden", type=int, default=64)
    p.add_argument("--lr", type=float, default=3e-4)
    p.add_argument("--gamma", type=float, default=0.99)
    p.add_argument("--gae-lambda", type=float, default=0.95)
    p.add_argument("--update-epochs", type=int, default=4)
    p.add_argument("--minibatches", type=int, default=4)
    p.add_argument("--clip-coef", type=float, default=0.2)
    p.add_argument("--ent-coef", type=float, default=0.0)
    p.add_argument("--vf-coef", type=float, default=0.5)
    p.add_argument("--max-grad-norm", type=float, default=0.5)
    p.add_argument("--uavs", type=int, default=None)
    p.add_argument("--mines", type=int, default=None)
    p.add_argument("--targets", type=int, default=None)
    p.add_argument("--max-steps", type=int, default=None, help="episode step limit")
    return p.parse_args(argv)


# --- a two-hidden-layer tanh MLP, its forward and backward passes -----------


def mlp_init(rng, sizes, out_scale):
    params = []
    for i, (d_in, d_out) in enumerate(zip(sizes[:-1], sizes[1:])):
        scale = out_scale if i == len(sizes) - 2 else np.sqrt(2.0)
        w = rng.standard_normal((d_in, d_out)) * scale / np.sqrt(d_in)
        params += [w, np.zeros(d_out)]
    return params


def mlp_forward(params, x):
    """Returns the output and what the backward pass needs."""
    acts = [x]
    h = x
    for i in range(0, len(params), 2):
        h = h @ params[i] + params[i + 1]
        if i < len(params) - 2:
            h = np.tanh(h)
        acts.append(h)
    return h, acts


def mlp_backward(params, acts, grad_out):
    grads = [None] * len(params)
    g = grad_out
    for i in reversed(range(0, len(params), 2)):
        grads[i] = acts[i // 2].T @ g
        grads[i + 1] = g.sum(axis=0)
        if i > 0:
            g = (g @ params[i].T) * (1.0 - acts[i // 2] ** 2)
    return grads


class Adam:
    def __init__(self, params, lr):
        self.lr, self.t = lr, 0
        self.m = [np.zeros_like(p) for p in params]
        self.v = [np.zeros_like(p) for p in params]

    def step(self, params, grads, b1=0.9, b2=0.999, eps=1e-5):
        self.t += 1
        for p, g, m, v in zip(params, grads, self.m, self.v):
            m[...] = b1 * m + (1 - b1) * g
            v[...] = b2 * v + (1 - b2) * g * g
            p -= self.lr * (m / (1 - b1**self.t)) / (np.sqrt(v / (1 - b2**self.t)) + eps)


def clip_grads(grads, max_norm):
    norm = np.sqrt(sum(float(np.sum(g * g)) for g in grads))
    if norm > max_norm:
        grads = [g * (max_norm / (norm + 1e-6)) for g in grads]
    return grads, norm


def ppo_loss(actor, critic, log_std, batch, args):
    """The clipped PPO loss of a minibatch and its gradient, by hand:
    (loss, [actor grads..., critic grads..., log_std grad])."""
    obs, act, old_logp, adv, ret = batch
    adv = (adv - adv.mean()) / (adv.std() + 1e-8)
    mean, a_acts = mlp_forward(actor, obs)
    value, c_acts = mlp_forward(critic, obs)
    std = np.exp(log_std)
    z = (act - mean) / std
    logp = -0.5 * np.sum(z**2 + 2 * log_std + np.log(2 * np.pi), axis=1)
    ratio = np.exp(logp - old_logp)
    unclipped = ratio * adv
    clipped = np.clip(ratio, 1 - args.clip_coef, 1 + args.clip_coef) * adv
    m = len(obs)
    entropy = np.sum(log_std) + 0.5 * len(log_std) * (1.0 + np.log(2 * np.pi))
    loss = (-np.mean(np.minimum(unclipped, clipped)) - args.ent_coef * entropy
            + args.vf_coef * 0.5 * np.mean((value[:, 0] - ret) ** 2))
    # d(loss)/d(logp): -adv * ratio where the unclipped term is the minimum.
    g_logp = np.where(unclipped <= clipped, -adv * ratio, 0.0) / m
    g_mean = g_logp[:, None] * (z / std)
    g_log_std = np.sum(g_logp[:, None] * (z**2 - 1.0), axis=0) - args.ent_coef
    g_value = args.vf_coef * (value[:, 0] - ret)[:, None] / m
    grads = mlp_backward(actor, a_acts, g_mean) + mlp_backward(critic, c_acts, g_value) + [g_log_std]
    return loss, grads


def main(argv=None):
    args = parse_args(argv)
    rng = np.random.default_rng(args.seed)
    scenario = {k: v for k, v in dict(uavs=args.uavs, mines=args.mines, targets=args.targets,
                                       max_steps=args.max_steps).items() if v is not None}
    envs = glide.JointVectorEnv(args.num_envs, **scenario)
    obs_dim = envs.single_observation_space.shape[0]
    act_dim = envs.single_action_space.shape[0]
    actor = mlp_init(rng, [obs_dim, args.hidden, args.hidden, act_dim], 0.01)
    critic = mlp_init(rng, [obs_dim, args.hidden, args.hidden, 1], 1.0)
    log_std = np.zeros(act_dim)
    params = actor + critic + [log_std]
    n_actor = len(actor)
    opt = Adam(params, args.lr)

    T, N = args.num_steps, args.num_envs
    obs_buf = np.zeros((T, N, obs_dim))
    act_buf = np.zeros((T, N, act_dim))
    logp_buf = np.zeros((T, N))
    rew_buf = np.zeros((T, N))
    val_buf = np.zeros((T, N))
    next_val_buf = np.zeros((T, N))  # the value to bootstrap from after step t
    end_buf = np.zeros((T, N))  # 1 where the episode ended at step t
    mask_buf = np.zeros((T, N))  # 0 for the steps that only reset

    obs, _ = envs.reset(seed=args.seed)
    resetting = np.zeros(N, dtype=bool)
    episode_return, finished = np.zeros(N), []
    updates = max(1, args.total_steps // (T * N))
    start = time.time()
    for update in range(1, updates + 1):
        opt.lr = args.lr * (1.0 - (update - 1) / updates)
        for t in range(T):
            x = obs.astype(np.float64)
            mean, _ = mlp_forward(actor, x)
            value = mlp_forward(critic, x)[0][:, 0]
            std = np.exp(log_std)
            action = mean + std * rng.standard_normal(mean.shape)
            logp = -0.5 * np.sum(((action - mean) / std) ** 2 + 2 * log_std + np.log(2 * np.pi), axis=1)
            next_obs, reward, terminated, truncated, _ = envs.step(np.clip(action, -1, 1).astype(np.float32))
            obs_buf[t], act_buf[t], logp_buf[t], val_buf[t] = x, action, logp, value
            rew_buf[t], mask_buf[t] = reward, ~resetting
            ended = (terminated | truncated) & ~resetting
            end_buf[t] = ended
            # Bootstrap: 0 after a termination, the final observation's value
            # after a truncation, the next observation's value otherwise.
            v_next = mlp_forward(critic, next_obs.astype(np.float64))[0][:, 0]
            next_val_buf[t] = np.where(terminated & ~resetting, 0.0, v_next)
            episode_return += np.where(resetting, 0.0, reward)
            for i in np.flatnonzero(ended):
                finished.append(episode_return[i])
                episode_return[i] = 0.0
            resetting = ended
            obs = next_obs

        # GAE, walking back; an ended episode does not carry advantages over.
        adv = np.zeros((T, N))
        last = np.zeros(N)
        for t in reversed(range(T)):
            delta = rew_buf[t] + args.gamma * next_val_buf[t] - val_buf[t]
            carry = (1.0 - end_buf[t]) * (t + 1 < T) * mask_buf[min(t + 1, T - 1)]
            last = delta + args.gamma * args.gae_lambda * carry * last
            adv[t] = last
        ret = adv + val_buf

        keep = mask_buf.reshape(-1) > 0
        b_obs = obs_buf.reshape(-1, obs_dim)[keep]
        b_act = act_buf.reshape(-1, act_dim)[keep]
        b_logp, b_adv, b_ret = logp_buf.reshape(-1)[keep], adv.reshape(-1)[keep], ret.reshape(-1)[keep]
        size = len(b_obs)
        mb = max(1, size // args.minibatches)
        for _ in range(args.update_epochs):
            order = rng.permutation(size)
            for s in range(0, size, mb):
                idx = order[s:s + mb]
                batch = (b_obs[idx], b_act[idx], b_logp[idx], b_adv[idx], b_ret[idx])
                _, grads = ppo_loss(actor, critic, log_std, batch, args)
                grads, _ = clip_grads(grads, args.max_grad_norm)
                opt.step(params, grads)
        actor, critic, log_std = params[:n_actor], params[n_actor:-1], params[-1]
        recent = np.mean(finished[-20:]) if finished else float("nan")
        print(f"update {update}/{updates}  steps {update * T * N}  episodes {len(finished)}  "
              f"mean return (last 20) {recent:.2f}  {update * T * N / (time.time() - start):.0f} steps/s",
              flush=True)
    return finished


if __name__ == "__main__":
    main()
