#!/usr/bin/env bash
# The shipped policy of session 24 (E3), from the repo root after sessions 22's and 23's recipes
# (../s22/reproduce.sh, ../s23/reproduce.sh: runs/P2, runs/ld1..ld5.npz, runs/ed1*,ed2*.npz, runs/R6).
# One more env-DAgger round with R6 driving, in the training env whose foot forces now outlast the
# command by 0-0.3 s (TrainingEnvSettings.foot_force_release_s; session 23's rounds ran without it),
# two refits from P2's BC actor on all data (the new round weighted x1 and x3), and the shipped
# file: the mean action of R6 and the two refits.
set -euo pipefail
export MUJOCO_GL=egl PYTHONPATH=.
D=docs/results/learned-policy/scripts
LD="runs/ld1-a.npz runs/ld1-b.npz runs/ld2-a.npz runs/ld2-b.npz runs/ld3.npz runs/ld4.npz runs/ld5.npz"
ED="runs/ed1a.npz:1 runs/ed1b.npz:1 runs/ed2a.npz:1 runs/ed2b.npz:1"
python $D/env_dagger.py runs/R6/policy.pt 0.2 2500 30 41 runs/ed4a.npz
python $D/env_dagger.py runs/R6/policy.pt 0.2 2500 50 42 runs/ed4b.npz
python $D/refit_loop.py runs/P2 runs/R9 3 10 $LD $ED runs/ed4a.npz:1 runs/ed4b.npz:1
python $D/refit_loop.py runs/P2 runs/R10 3 10 $LD $ED runs/ed4a.npz:3 runs/ed4b.npz:3
python $D/ensemble.py runs/P2 runs/E3 runs/R6/policy.pt runs/R9/policy.pt runs/R10/policy.pt
# ship: cp runs/E3/policy.onnx configs/policies/pedipulation.onnx (and .pt, .yaml)
# tried, not shipped (one network distilled from E3: 4 / 100 on the randomised bench):
# LABELS=runs/E3/policy.pt python $D/refit_loop.py runs/P2 runs/D1 3 10 $LD $ED runs/ed4a.npz:1 runs/ed4b.npz:1
