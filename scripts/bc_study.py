"""Offline behaviour cloning of the planner from dumped local views: can an MLP
of the actor's shape (two hidden layers of 256, ReLU) learn the planner's command
from the local view, in particular its swerve in the 3 steps after a mine is
found on the path? (docs/mission.md, "Why the mines remain".)

  MINE_HITS_DUMP=/tmp/views.bin cargo run --release -p glide-eval --example mine_hits -- \
      POLICY 1500 2000000          # the views the policy visits, with the planner's labels
  python3 scripts/bc_study.py /tmp/views.bin [ego] [EPOCHS]

Needs NumPy. Trains on the first 80% of the rows, reports the held-out error of
every epoch (all steps, and the alert steps), and the commands across the UAV's
velocity at the alert steps. `ego` adds a second network whose input also holds
each known mine's and target's offset from the UAV (a candidate observation);
WEIGHT=10 weights the alert steps 10 times in the loss; SKIPREF=1 skips the
reference input. Layout of the local view: the paper mission's 4/4/4 (74 values).
"""
import sys, os, numpy as np
D = 74
raw = np.fromfile(sys.argv[1], dtype='<f4').reshape(-1, D + 8)
obs, uav, act, alert = raw[:, :D], raw[:, D].astype(int), raw[:, D+1:D+4], raw[:, D+4] > 0.5
# TARGET=velocity: fit the planner's desired velocity over the speed limit
# instead, and fly it as the planner does: the command is that velocity's
# difference from the UAV's (obs[4:7], also over the limit) times GAIN =
# V / (a dt) (1.8 on the paper mission: 90 m/s, 50 m/s^2, 1 s), clipped.
VELOCITY = os.environ.get("TARGET") == "velocity"
GAIN = 90.0 / (50.0 * 1.0)
desired = raw[:, D+5:D+8]
to_command = lambda y, o: np.clip(GAIN * (y - o[:, 4:7]), -1, 1)
print("planner's command from its velocity: max |error|", np.abs(to_command(desired, obs) - act).max())
n = len(obs); cut = int(0.8 * n)
print("samples", n, "alert fraction", alert.mean())
onehot = np.eye(4, dtype=np.float32)[uav]
def ego(o):
    # Per mine: live-found flag, offset from own position (detection ranges), distance, 1/distance.
    own = o[:, 1:3]
    feats = []
    for j in range(4):
        m = o[:, 19 + 3*j: 21 + 3*j]; flag = o[:, 21 + 3*j]
        live = ((flag > 0.5) & ~((m[:, 0] == -1) & (m[:, 1] == -1))).astype(np.float32)
        d = (m - own) * (500.0 / 300.0)
        r = np.sqrt((d**2).sum(1)) + 1e-3
        feats += [live, d[:, 0]*live, d[:, 1]*live, r*live, np.minimum(1/r, 10)*live]
    for j in range(4):
        t = o[:, 7 + 3*j: 9 + 3*j]; up = o[:, 9 + 3*j]
        d = (t - own) * (500.0 / 300.0)
        r = np.sqrt((d**2).sum(1)) + 1e-3
        feats += [d[:, 0]*up, d[:, 1]*up, r*up]
    return np.stack(feats, 1).astype(np.float32)
variants = {} if os.environ.get("SKIPREF") else {"reference": np.hstack([obs, onehot])}
if len(sys.argv) > 2 and sys.argv[2] == "ego":
    variants["with egocentric mines+targets"] = np.hstack([obs, onehot, ego(obs)])
rng = np.random.default_rng(0)
import os
WEIGHT = float(os.environ.get("WEIGHT", "1"))
for name, X in variants.items():
    mu, sd = X[:cut].mean(0), X[:cut].std(0) + 1e-4
    Xn = np.clip((X - mu) / sd, -10, 10).astype(np.float32)
    sizes = [X.shape[1], 256, 256, 3]
    W = [(rng.standard_normal((a, b)) * np.sqrt(2.0 / a)).astype(np.float32) for a, b in zip(sizes, sizes[1:])]
    B = [np.zeros(b, np.float32) for b in sizes[1:]]
    params = W + B
    m1 = [np.zeros_like(p) for p in params]; m2 = [np.zeros_like(p) for p in params]
    lr, t = 1e-3, 0
    def fwd(x):
        hs = [x]
        for l in range(3):
            z = hs[-1] @ W[l] + B[l]
            hs.append(np.maximum(z, 0) if l < 2 else z)
        return hs
    for epoch in range(int(sys.argv[3]) if len(sys.argv) > 3 else 20):
        perm = rng.permutation(cut)
        for k in range(0, cut, 512):
            idx = perm[k:k+512]
            hs = fwd(Xn[idx]); y = (desired if VELOCITY else act)[idx]
            wts = np.where(alert[idx], WEIGHT, 1.0)[:, None].astype(np.float32)
            g = wts * (hs[-1] - y) / len(idx)
            gW, gB = [None]*3, [None]*3
            for l in (2, 1, 0):
                gW[l] = hs[l].T @ g; gB[l] = g.sum(0)
                if l > 0:
                    g = (g @ W[l].T) * (hs[l] > 0)
            t += 1
            for i, gr in enumerate(gW + gB):
                m1[i] = 0.9*m1[i] + 0.1*gr; m2[i] = 0.999*m2[i] + 0.001*gr*gr
                step = lr * (m1[i]/(1-0.9**t)) / (np.sqrt(m2[i]/(1-0.999**t)) + 1e-8)
                (W + B)[i] -= step
        pred = fwd(Xn[cut:])[-1]; y = act[cut:]; a = alert[cut:]
        if VELOCITY:
            pred = to_command(pred, obs[cut:])
        err = np.sqrt(((pred - y)**2).sum(1))
        # Across-velocity components (left positive).
        v = obs[cut:, 4:6]; vn = np.sqrt((v**2).sum(1)) + 1e-6
        across = lambda c: (v[:, 0]*c[:, 1] - v[:, 1]*c[:, 0]) / vn
        ap, aq = across(pred), across(y)
        print(f"{name:30s} epoch {epoch:2d} held-out |err| all {err.mean():.3f} alert {err[a].mean():.3f}  "
              f"alert |across| pred {np.abs(ap[a]).mean():.3f} planner {np.abs(aq[a]).mean():.3f} same side {(ap[a]*aq[a] > 0).mean():.3f}", flush=True)
