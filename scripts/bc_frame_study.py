"""Offline behaviour cloning of the planner, as scripts/bc_study.py, with the
actor's input and output in the UAV's frame of flight (docs/mission.md, "Seen
from the UAV"): does an MLP (256-256 ReLU) learn the planner's swerve in the 3
steps after a mine is found on the path when each known mine's and target's
offset is given along and across the UAV's velocity, and when its command is
also fitted in that frame?

  MINE_HITS_DUMP=/tmp/views.bin cargo run --release -p glide-eval --example mine_hits -- \
      docs/results/teacher/dglide-teacher-std0.5-3m-s1/policy.glpf 1500 2000000
  python3 scripts/bc_frame_study.py /tmp/views.bin [EPOCHS]     # ONLY=reference,vframe-in-out

Variants: `reference` (the local view and the UAV's one-hot id), `ego` (plus
each entity's offset in the arena's axes), `vframe-in` (plus the offsets along
and across the velocity, the lateral miss distance of mines ahead, the speed),
`vframe-in-out` (the same, the command fitted in the velocity frame and turned
back). Prints the held-out error per epoch (all steps, alert steps), the
command's magnitude across the line of flight at the alert steps against the
planner's, and how often it is on the planner's side; every fifth epoch the
training views' error too. HIDDEN=512,512,512 sets the hidden widths (default
256,256, the actor's). Needs NumPy; the 4/4/4 paper mission's 74-value view.
"""
import sys, os, numpy as np
D = 74
raw = np.fromfile(sys.argv[1], dtype='<f4').reshape(-1, D + 8)
obs, uav, act, alert = raw[:, :D], raw[:, D].astype(int), raw[:, D+1:D+4], raw[:, D+4] > 0.5
n = len(obs); cut = int(0.8 * n)
print("samples", n, "alert fraction", alert.mean(), flush=True)
onehot = np.eye(4, dtype=np.float32)[uav]
v = obs[:, 4:6]; vn = np.sqrt((v**2).sum(1))
slow = vn < 1e-3
h = np.where(slow[:, None], np.array([1.0, 0.0], np.float32), v / np.maximum(vn, 1e-3)[:, None])  # heading
c, s = h[:, 0], h[:, 1]
def rot(d):  # world -> (along, left)
    return np.stack([c*d[:, 0] + s*d[:, 1], -s*d[:, 0] + c*d[:, 1]], 1)
def unrot(d):
    return np.stack([c*d[:, 0] - s*d[:, 1], s*d[:, 0] + c*d[:, 1]], 1)
own = obs[:, 1:3]
def entity_feats(frame):
    feats = []
    for j in range(4):
        m = obs[:, 19+3*j:21+3*j]; flag = obs[:, 21+3*j]
        live = ((flag > 0.5) & ~((m[:, 0] == -1) & (m[:, 1] == -1))).astype(np.float32)
        d = (m - own) * (500.0/300.0)
        if frame: d = rot(d)
        r = np.sqrt((d**2).sum(1)) + 1e-3
        feats += [live, d[:, 0]*live, d[:, 1]*live, r*live, np.minimum(1/r, 10)*live]
        if frame:  # lateral miss distance if ahead, and the sign
            ahead = (d[:, 0] > 0).astype(np.float32)
            feats += [ahead*live, np.abs(d[:, 1])*ahead*live, np.sign(d[:, 1])*ahead*live]
    for j in range(4):
        t = obs[:, 7+3*j:9+3*j]; up = obs[:, 9+3*j]
        d = (t - own) * (500.0/300.0)
        if frame: d = rot(d)
        r = np.sqrt((d**2).sum(1)) + 1e-3
        feats += [d[:, 0]*up, d[:, 1]*up, r*up]
    return np.stack(feats, 1).astype(np.float32)
ax = np.concatenate([rot(act[:, :2]), act[:, 2:3]], 1).astype(np.float32)  # command in frame
variants = {
  "reference": (np.hstack([obs, onehot]), False),
  "ego": (np.hstack([obs, onehot, entity_feats(False)]), False),
  "vframe-in": (np.hstack([obs, onehot, entity_feats(True), vn[:, None]]), False),
  "vframe-in-out": (np.hstack([obs, onehot, entity_feats(True), vn[:, None]]), True),
}
only = os.environ.get("ONLY")
# HIDDEN=512,512,512: the hidden widths (default the actor's 256-256).
HIDDEN = [int(w) for w in os.environ.get("HIDDEN", "256,256").split(",")]
rng = np.random.default_rng(0)
EPOCHS = int(sys.argv[2]) if len(sys.argv) > 2 else 10
for name, (X, out_frame) in variants.items():
    if only and name not in only.split(","): continue
    Y = ax if out_frame else act
    mu, sd = X[:cut].mean(0), X[:cut].std(0) + 1e-4
    Xn = np.clip((X - mu) / sd, -10, 10).astype(np.float32)
    sizes = [X.shape[1], *HIDDEN, 3]
    L = len(sizes) - 1
    W = [(rng.standard_normal((a, b)) * np.sqrt(2.0 / a)).astype(np.float32) for a, b in zip(sizes, sizes[1:])]
    B = [np.zeros(b, np.float32) for b in sizes[1:]]
    P = W + B
    m1 = [np.zeros_like(p) for p in P]; m2 = [np.zeros_like(p) for p in P]
    lr, t = 1e-3, 0
    def fwd(x):
        hs = [x]
        for l in range(L):
            z = hs[-1] @ W[l] + B[l]
            hs.append(np.maximum(z, 0) if l < L - 1 else z)
        return hs
    for epoch in range(EPOCHS):
        perm = rng.permutation(cut)
        for k in range(0, cut, 512):
            idx = perm[k:k+512]
            hs = fwd(Xn[idx]); g = (hs[-1] - Y[idx]) / len(idx)
            gW, gB = [None]*L, [None]*L
            for l in reversed(range(L)):
                gW[l] = hs[l].T @ g; gB[l] = g.sum(0)
                if l > 0: g = (g @ W[l].T) * (hs[l] > 0)
            t += 1
            for i, gr in enumerate(gW + gB):
                m1[i] = 0.9*m1[i] + 0.1*gr; m2[i] = 0.999*m2[i] + 0.001*gr*gr
                P[i] -= lr * (m1[i]/(1-0.9**t)) / (np.sqrt(m2[i]/(1-0.999**t)) + 1e-8)
        if epoch % 5 == 4 or epoch == EPOCHS - 1:
            pt = fwd(Xn[:cut])[-1]
            if out_frame:
                pt = np.concatenate([np.stack([c[:cut]*pt[:, 0] - s[:cut]*pt[:, 1], s[:cut]*pt[:, 0] + c[:cut]*pt[:, 1]], 1), pt[:, 2:3]], 1)
            pt = np.clip(pt, -1, 1); et = np.sqrt(((pt - act[:cut])**2).sum(1))
            print(f"   train |err| all {et.mean():.3f} alert {et[alert[:cut]].mean():.3f}", flush=True)
        pred = fwd(Xn[cut:])[-1]
        if out_frame:
            pred = np.concatenate([unrot_(pred[:, :2], cut) if False else np.stack([c[cut:]*pred[:, 0] - s[cut:]*pred[:, 1], s[cut:]*pred[:, 0] + c[cut:]*pred[:, 1]], 1), pred[:, 2:3]], 1)
        pred = np.clip(pred, -1, 1)
        y = act[cut:]; a = alert[cut:]
        err = np.sqrt(((pred - y)**2).sum(1))
        vv = obs[cut:, 4:6]; vnn = np.sqrt((vv**2).sum(1)) + 1e-6
        across = lambda cc: (vv[:, 0]*cc[:, 1] - vv[:, 1]*cc[:, 0]) / vnn
        ap, aq = across(pred), across(y)
        print(f"{name:14s} epoch {epoch:2d} |err| all {err.mean():.3f} alert {err[a].mean():.3f}  "
              f"alert |across| pred {np.abs(ap[a]).mean():.3f} planner {np.abs(aq[a]).mean():.3f} same side {(ap[a]*aq[a] > 0).mean():.3f}", flush=True)
