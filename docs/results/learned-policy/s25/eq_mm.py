import importlib.util, sys, numpy as np
sys.path.insert(0, "/work/main")
from pedipush.config import load_config
from pedipush.control.contact import MismatchModel as New
spec = importlib.util.spec_from_file_location("oldc", "/tmp/wt-base/pedipush/control/contact.py")
old = importlib.util.module_from_spec(spec); sys.modules["oldc"] = old; spec.loader.exec_module(old)
cfg = load_config()
s = cfg.control.contact
rng = np.random.default_rng(0)
a, b = old.MismatchModel(s), New(s)
worst = 0
for i in range(3000):
    res = rng.normal(0, 1.0, 3) * (5 if i % 97 == 0 else 1)
    g = rng.normal(0, 3, 3); g[rng.random(3) < 0.1] = 0.0
    v = rng.normal(0, 1, 3)
    t = i * 0.004
    ra = a.correct(res, g, v, 0.004, 50.0, i % 300 > 250, t)
    rb = b.correct(res, g, v, 0.004, 50.0, i % 300 > 250, t)
    worst = max(worst, np.abs(ra - rb).max(), np.abs(a.cov - b.cov).max(), np.abs(a.theta - b.theta).max())
print("max abs diff", worst, "theta", b.theta.round(3).tolist())
