#!/usr/bin/env bash
# The shipped policy of session 23 (run R6), from the repo root after session 22's recipe
# (../s22/reproduce.sh: runs/P2, runs/ld1..ld4.npz, runs/R3). Two more DAgger rounds, each in the
# training env and in the closed loop, all data aggregated, each refit from P2's BC actor:
#   env rounds: R3 (then R5) drives each env step w.p. 0.8, the model-based expert labels every
#   step (bc.collect), 40 000 steps at 30 N and at 50 N foot forces (loss weight x1);
#   loop round: R5 at beta 0.5 on the 35 development layouts (loss weight x3, as ld1..ld4).
# Session 23 ran each loop round as two halves in parallel (even / odd lines of the list).
set -euo pipefail
export MUJOCO_GL=egl PYTHONPATH=.
D=docs/results/learned-policy/scripts
L=($(grep -o 'docs/results/dev-s16/dev60-scenes/gen-100-[0-9]*.yaml' docs/results/learned-policy/s22/reproduce.sh))
LD="runs/ld1-a.npz runs/ld1-b.npz runs/ld2-a.npz runs/ld2-b.npz runs/ld3.npz runs/ld4.npz"
python $D/env_dagger.py runs/R3/policy.pt 0.2 2500 30 21 runs/ed1a.npz
python $D/env_dagger.py runs/R3/policy.pt 0.2 2500 50 22 runs/ed1b.npz
python $D/refit_loop.py runs/P2 runs/R5 3 10 $LD runs/ed1a.npz:1 runs/ed1b.npz:1
python $D/loop_dagger.py runs/R5/policy.pt 0.5 runs/ld5.npz "${L[@]}"
python $D/env_dagger.py runs/R5/policy.pt 0.2 2500 30 31 runs/ed2a.npz
python $D/env_dagger.py runs/R5/policy.pt 0.2 2500 50 32 runs/ed2b.npz
python $D/refit_loop.py runs/P2 runs/R6 3 10 $LD runs/ld5.npz runs/ed1a.npz:1 runs/ed1b.npz:1 runs/ed2a.npz:1 runs/ed2b.npz:1
