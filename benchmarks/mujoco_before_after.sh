#!/bin/bash
# Before/after MuJoCo episodes/s, side by side: whole `evobt transfer` processes, alternating.
# usage, from the repository root after make install: benchmarks/mujoco_before_after.sh BEFORE_COMMIT REPEATS EPISODES
# (BEFORE_COMMIT's src/ is unpacked to a temporary folder and run with the same .venv)
set -e
before=$(mktemp -d); git archive "$1" src | tar -x -C "$before"
FIG1="f( task_done? s( localise up f( have_block? s( tuck move_pick0 ) ) down pick move_place place ) )"
for r in $(seq "$2"); do
  for side in before after; do
    path=$([ $side = before ] && echo "$before/src" || echo "$PWD/src")
    echo "$side $(PYTHONPATH=$path /usr/bin/time -f '%e %U %S' .venv/bin/python -m evobt transfer "$FIG1" --episodes "$3" --json 2>&1 >/dev/null)"
  done
done | python3 -c "
import sys, statistics
wall, cpu = {}, {}
for line in sys.stdin:
    side, elapsed, user, system = line.split()
    wall.setdefault(side, []).append(float(elapsed)); cpu.setdefault(side, []).append(float(user) + float(system))
n = int(sys.argv[1])
for side in ('before', 'after'):
    w, c = statistics.median(wall[side]), statistics.median(cpu[side])
    print(f'{side}: {len(wall[side])} processes of {n} episodes, median wall {w:.2f} s ({n / w:.3f} episodes/s), median CPU {c:.2f} s ({n / c:.3f} episodes/s)')
for name, d in (('wall', wall), ('CPU', cpu)):
    print(f'after / before, {name}: {statistics.median(d[\"before\"]) / statistics.median(d[\"after\"]):.2f}x episodes/s')
" "$3"
rm -rf "$before"
