#!/usr/bin/env bash
# The shipped policy of session 22 (run R3), from the repo root on this 2-core CPU machine:
# a cpu-small run from scratch (run P2), then four rounds of DAgger in the closed loop on the 35
# development layouts of seed 100 that need a push (scene files in docs/results/dev-s16/dev60-scenes),
# then a 10-epoch refit of P2's BC actor on P2's data + the loop data (loop samples weigh x3).
# Each loop round runs one trial per layout (trial 0); session 22 ran rounds 1 and 2 as two
# halves in parallel (odd / even lines of the list), which gives other random draws.
set -euo pipefail
export MUJOCO_GL=egl PYTHONPATH=.
D=docs/results/learned-policy/scripts
L=(docs/results/dev-s16/dev60-scenes/gen-100-0002.yaml docs/results/dev-s16/dev60-scenes/gen-100-0004.yaml docs/results/dev-s16/dev60-scenes/gen-100-0005.yaml docs/results/dev-s16/dev60-scenes/gen-100-0006.yaml docs/results/dev-s16/dev60-scenes/gen-100-0007.yaml docs/results/dev-s16/dev60-scenes/gen-100-0010.yaml docs/results/dev-s16/dev60-scenes/gen-100-0012.yaml docs/results/dev-s16/dev60-scenes/gen-100-0013.yaml docs/results/dev-s16/dev60-scenes/gen-100-0014.yaml docs/results/dev-s16/dev60-scenes/gen-100-0015.yaml docs/results/dev-s16/dev60-scenes/gen-100-0017.yaml docs/results/dev-s16/dev60-scenes/gen-100-0018.yaml docs/results/dev-s16/dev60-scenes/gen-100-0021.yaml docs/results/dev-s16/dev60-scenes/gen-100-0023.yaml docs/results/dev-s16/dev60-scenes/gen-100-0025.yaml docs/results/dev-s16/dev60-scenes/gen-100-0027.yaml docs/results/dev-s16/dev60-scenes/gen-100-0028.yaml docs/results/dev-s16/dev60-scenes/gen-100-0031.yaml docs/results/dev-s16/dev60-scenes/gen-100-0032.yaml docs/results/dev-s16/dev60-scenes/gen-100-0033.yaml docs/results/dev-s16/dev60-scenes/gen-100-0035.yaml docs/results/dev-s16/dev60-scenes/gen-100-0038.yaml docs/results/dev-s16/dev60-scenes/gen-100-0039.yaml docs/results/dev-s16/dev60-scenes/gen-100-0044.yaml docs/results/dev-s16/dev60-scenes/gen-100-0045.yaml docs/results/dev-s16/dev60-scenes/gen-100-0046.yaml docs/results/dev-s16/dev60-scenes/gen-100-0047.yaml docs/results/dev-s16/dev60-scenes/gen-100-0048.yaml docs/results/dev-s16/dev60-scenes/gen-100-0049.yaml docs/results/dev-s16/dev60-scenes/gen-100-0050.yaml docs/results/dev-s16/dev60-scenes/gen-100-0052.yaml docs/results/dev-s16/dev60-scenes/gen-100-0053.yaml docs/results/dev-s16/dev60-scenes/gen-100-0054.yaml docs/results/dev-s16/dev60-scenes/gen-100-0056.yaml docs/results/dev-s16/dev60-scenes/gen-100-0059.yaml )
pedipush train-policy --preset cpu-small --out runs/P2
python $D/loop_dagger.py runs/P1/export/policy.pt 0.4 runs/ld1.npz "${L[@]}"   # P1: cpu-small with inward sweeps only (runP1.preset.yaml here; presets.py edited for it)
python $D/loop_dagger.py runs/P2/export/policy.pt 0.6 runs/ld2.npz "${L[@]}"
DART=0.03 python $D/loop_dagger.py runs/P2/export/policy.pt 1.0 runs/ld3.npz "${L[@]}"   # the expert drives
python $D/refit_loop.py runs/P2 runs/R2 3 10 runs/ld1.npz runs/ld2.npz runs/ld3.npz
python $D/loop_dagger.py runs/R2/policy.pt 0.5 runs/ld4.npz "${L[@]}"
python $D/refit_loop.py runs/P2 runs/R3 3 10 runs/ld1.npz runs/ld2.npz runs/ld3.npz runs/ld4.npz
