# interleaved A/B of the control bench tick: base tree vs new tree
for i in 1 2 3; do
 for t in /tmp/wt-base /work/main; do
  cd $t && MUJOCO_GL=egl PYTHONPATH=$t /work/main/.venv/bin/python -c "
import sys; sys.argv=['x']
from pedipush.config import load_config
from cli.control_cmd import control_bench
cfg = load_config(overrides=['control.policy=learned'])
r = control_bench(cfg, runs=12, seed=0, nominal=True)
print('$t', 'p50 %.3f p99 %.3f cpu p99 %.3f rms %.4f falls %d' % (r['control_tick_ms']['p50'], r['control_tick_ms']['p99'], r['control_tick_cpu_ms']['p99'], r['tracking_rms_m'], r['falls']))
" 2>&1 | grep -v leaked | tail -1
 done
done
