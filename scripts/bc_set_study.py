"""Offline behaviour cloning of the planner, as scripts/bc_frame_study.py (the
same views, split and metrics), with a set model: does a shared encoder per
kind of entity (targets, found mines, teammates, each a row in the UAV's frame
of flight), pooled, fit the planner's command in the 3 steps after a mine is
found on the path better than the 256-256 MLP (docs/mission.md, "The set body")?

  MINE_HITS_DUMP=/tmp/views.bin cargo run --release -p glide-eval --example mine_hits -- \
      docs/results/teacher/dglide-teacher-std0.5-3m-s1/policy.glpf 1500 2000000
  $GLIDE_TORCH_VENV/bin/python scripts/bc_set_study.py /tmp/views.bin [EPOCHS]

Variants (ONLY=mlp,set-mean): `mlp` (the view, the own features and every
entity's row flattened, masked), `set-mean`, `set-max`, `set-meanmax` (each
kind's codes pooled by their mean, their max, or both). ENC=1 gives the
encoders one layer (the set body's; default two), H=32 their width (default
64). Needs PyTorch (the venv of scripts/test_torch.sh); the 4/4/4 paper
mission's 74-value view. Prints per epoch the held-out error (all steps, alert
steps), the training views' alert-step error, the command across the line of
flight at the alert steps against the planner's, and how often it is on the
planner's side.
"""
import sys, os, numpy as np, torch, torch.nn as nn
torch.set_num_threads(2); torch.manual_seed(0)
D = 74; T = M = N = 4
raw = np.fromfile(sys.argv[1], dtype='<f4').reshape(-1, D + 8)
obs, act, alert = raw[:, :D], raw[:, D+1:D+4], raw[:, D+4] > 0.5
n = len(obs); cut = int(0.8 * n)
v = obs[:, 4:6]; vn = np.sqrt((v**2).sum(1)); slow = vn < 1e-3
h = np.where(slow[:, None], np.array([1.0, 0.0], np.float32), v / np.maximum(vn, 1e-3)[:, None])
c, s = h[:, 0], h[:, 1]
rot = lambda d: np.stack([c*d[:, 0] + s*d[:, 1], -s*d[:, 0] + c*d[:, 1]], 1)
own = obs[:, 1:3]
def ego(p):
    d = rot((p - own) * (500.0/300.0)); r = np.sqrt((d**2).sum(1)) + 1e-3
    return [d[:, 0], d[:, 1], r, np.minimum(1/r, 10)]
mines, mmask, tg, tmask, mates, amask = [], [], [], [], [], []
for j in range(M):
    m = obs[:, 19+3*j:21+3*j]; flag = obs[:, 21+3*j]
    live = ((flag > 0.5) & ~((m[:, 0] == -1) & (m[:, 1] == -1))).astype(np.float32)
    mines.append(np.stack(ego(m), 1)); mmask.append(live)
for j in range(T):
    t = obs[:, 7+3*j:9+3*j]; up = obs[:, 9+3*j]
    tg.append(np.stack(ego(t), 1)); tmask.append(up)
for j in range(N-1):
    u = obs[:, 31+7*j:38+7*j]; mb = obs[:, 58+5*j:63+5*j]
    rv = rot(u[:, 4:6])
    mates.append(np.concatenate([np.stack(ego(u[:, 1:3]), 1), u[:, 3:4], rv, u[:, 6:7], mb[:, 3:5]], 1)); amask.append(u[:, 0])
selff = np.concatenate([obs[:, 0:7], obs[:, 52:53], obs[:, 53:58], obs[:, 73:74], vn[:, None]], 1)
S = lambda L: torch.tensor(np.stack(L, 1), dtype=torch.float32)
ent = {"mine": (S(mines), S(mmask)), "target": (S(tg), S(tmask)), "mate": (S(mates), S(amask))}
X_self = torch.tensor(selff, dtype=torch.float32)
flat = torch.cat([torch.tensor(obs), X_self] + [ (e * m[..., None]).flatten(1) for e, m in ent.values()], 1)
Y = torch.tensor(act)
def norm(x):
    mu = x[:cut].mean(0); sd = x[:cut].std(0) + 1e-4
    return ((x - mu) / sd).clamp(-10, 10)
flat = norm(flat); X_self = norm(X_self)
entn = {}
for k, (e, m) in ent.items():
    ee = e[:cut][m[:cut] > 0.5]; mu = ee.mean(0); sd = ee.std(0) + 1e-4
    entn[k] = (((e - mu) / sd).clamp(-10, 10) * m[..., None], m)
class SetNet(nn.Module):
    def __init__(self, pool, H=int(os.environ.get("H", "64"))):
        super().__init__(); self.pool = pool
        L1 = os.environ.get("ENC") == "1"
        self.enc = nn.ModuleDict({k: (nn.Sequential(nn.Linear(e.shape[2], H), nn.ReLU()) if L1 else nn.Sequential(nn.Linear(e.shape[2], H), nn.ReLU(), nn.Linear(H, H), nn.ReLU())) for k, (e, _) in entn.items()})
        width = X_self.shape[1] + len(entn) * H * (2 if pool == "meanmax" else 1)
        self.body = nn.Sequential(nn.Linear(width, 256), nn.ReLU(), nn.Linear(256, 256), nn.ReLU(), nn.Linear(256, 3))
    def forward(self, idx):
        parts = [X_self[idx]]
        for k, (e, m) in entn.items():
            z = self.enc[k](e[idx]); mm = m[idx][..., None]
            mean = (z * mm).sum(1) / mm.sum(1).clamp(min=1)
            mx = (z * mm - (1 - mm) * 1e4).max(1).values * (mm.sum(1) > 0)
            parts += {"mean": [mean], "max": [mx], "meanmax": [mean, mx]}[self.pool]
        return self.body(torch.cat(parts, 1))
class Mlp(nn.Module):
    def __init__(self):
        super().__init__(); self.body = nn.Sequential(nn.Linear(flat.shape[1], 256), nn.ReLU(), nn.Linear(256, 256), nn.ReLU(), nn.Linear(256, 3))
    def forward(self, idx): return self.body(flat[idx])
EPOCHS = int(sys.argv[2]) if len(sys.argv) > 2 else 10
vel = torch.tensor(obs[cut:, 4:6]); vnn = vel.norm(dim=1) + 1e-6
across = lambda cc: (vel[:, 0]*cc[:, 1] - vel[:, 1]*cc[:, 0]) / vnn
al = torch.tensor(alert)
for name in os.environ.get("ONLY", "mlp,set-mean,set-max,set-meanmax").split(","):
    net = Mlp() if name == "mlp" else SetNet(name[4:])
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    for epoch in range(EPOCHS):
        perm = torch.randperm(cut)
        for k in range(0, cut, 512):
            idx = perm[k:k+512]
            loss = ((net(idx) - Y[idx])**2).sum(1).mean() / 2
            opt.zero_grad(); loss.backward(); opt.step()
        with torch.no_grad():
            te = torch.arange(cut, n); pred = net(te).clamp(-1, 1); y = Y[cut:]
            err = (pred - y).norm(dim=1); a = al[cut:]
            ap, aq = across(pred), across(y)
            tr = torch.arange(0, cut); pt = net(tr).clamp(-1, 1); et = (pt - Y[:cut]).norm(dim=1)
        print(f"{name:12s} epoch {epoch:2d} |err| all {err.mean():.3f} alert {err[a].mean():.3f} train-alert {et[al[:cut]].mean():.3f} "
              f"|across| {ap[a].abs().mean():.3f} planner {aq[a].abs().mean():.3f} same side {((ap[a]*aq[a]) > 0).float().mean():.3f}", flush=True)
