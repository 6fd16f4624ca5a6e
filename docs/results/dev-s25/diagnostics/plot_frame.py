import sys, numpy as np, matplotlib; matplotlib.use("Agg"); import matplotlib.pyplot as plt
d = np.load(sys.argv[1]); u, v, z = d["u"], d["v"], d["z"]; x = u - float(d["u0"])
S = d["sensor"]
fig, ax = plt.subplots(1, 2, figsize=(14, 6))
sc = ax[0].scatter(v, x, c=z, s=1, cmap="viridis"); ax[0].set_xlabel("v (lateral, frame)"); ax[0].set_ylabel("x along stairs"); plt.colorbar(sc, ax=ax[0], label="z")
ax[0].invert_xaxis(); ax[0].set_title(f"points (stair-frame x vs lateral v); width {float(d['width']):.2f}")
c, s = np.cos(float(d["yaw"])), np.sin(float(d["yaw"]))
cam = S[:3, 3]; cu = cam[0]*c + cam[1]*s - float(d["u0"]); cv = -cam[0]*s + cam[1]*c
ax[0].plot([cv], [cu], "r*", ms=15)
for i in range(1, 6): ax[0].axhline(i * float(d["run_fit"]), color="gray", lw=0.5)
ax[1].scatter(v, z, c=x, s=1); ax[1].set_xlabel("v"); ax[1].set_ylabel("z"); ax[1].invert_xaxis()
plt.tight_layout(); plt.savefig(sys.argv[2], dpi=80)
print("camera stair-frame x %.2f v %.2f" % (cu, cv), "v range", v.min(), v.max())
