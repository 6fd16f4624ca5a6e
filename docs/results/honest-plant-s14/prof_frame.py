import time, numpy as np, cProfile, pstats
from pedipush.config import load_config
from sim_backend.backend import open_sim_backend
cfg = load_config()
sim = cfg.sim.model_copy(update={"camera_rate_hz": 10.0, "realtime": False})
cfg = cfg.model_copy(update={"sim": sim})
b = open_sim_backend(cfg, always_on=True)
cam = b.camera
cam.connect()
for _ in range(5): cam.capture()
pr = cProfile.Profile(); pr.enable()
for _ in range(40): cam.capture()
pr.disable()
pstats.Stats(pr).sort_stats("tottime").print_stats(18)
b.close()
