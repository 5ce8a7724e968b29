#!/usr/bin/env bash
# The runs behind docs/results.md. Each row: `benches/results.sh ROW` (or no argument for
# the rows this 2-core machine finishes in minutes). Run directories go to runs/results/,
# and each run's plots, metrics and summary are copied to docs/results/ROW/.
#
#   row               command                                                        expect (2 vCPU)
#   frozenlake4x4     stlc run tasks/frozenlake4x4.task                              ~1 min
#   frozenlake8x8     stlc run tasks/frozenlake8x8.task                              ~5 min
#   panda_reach       stlc run tasks/panda_reach.task --set learn.timesteps=10000    ~5 min
#   door_short        Door, 2 cycles x 2 000 steps, 5 evaluation episodes            ~10 min
#   pick_place_short  Pick-and-Place, 2 cycles x 2 000 steps, 10 evaluation episodes ~5 min
#   door              stlc run tasks/door.task (200k steps, SBX TQC, symmetric demos)  ~2-2.5 h
#   pick_place        stlc run tasks/pick_place.task (300k steps, SBX TQC + HER)       ~2 h (116 min on host B)
#   door_full         the paper's table, tasks/door_paper.task (5e6 steps / 25 cycles) ~1.5-2 days (TQC at 30-40 steps/s)
#   pick_place_full   the paper's table, tasks/pick_place_paper.task (1e7 steps)       ~3-4 days (more: [512]x3, batch 2048)
set -euo pipefail
cd "$(dirname "$0")/.."
STLC=.venv/bin/stlc
run() {
  local row=$1; shift
  rm -rf "runs/results/$row"
  "$STLC" run "$@" --out "runs/results/$row" --no-progress
  mkdir -p "docs/results/$row"
  cp runs/results/$row/plots/*.png runs/results/$row/metrics.csv runs/results/$row/summary.json "docs/results/$row/"
  if [ -f "runs/results/$row/curve.csv" ]; then cp "runs/results/$row/curve.csv" "docs/results/$row/"; fi
}
row() {
  case $1 in
    frozenlake4x4) run frozenlake4x4 tasks/frozenlake4x4.task ;;
    frozenlake8x8) run frozenlake8x8 tasks/frozenlake8x8.task ;;
    panda_reach) run panda_reach tasks/panda_reach.task --set learn.timesteps=10000 ;;
    door_short) run door_short tasks/door.task --set learn.timesteps=4000 --set learn.cycles=2 \
      --set learn.candidate_size=5 --set learn.eval_seeds=[17] --set learn.eval_episodes=5 ;;
    pick_place_short) run pick_place_short tasks/pick_place.task --set learn.timesteps=4000 \
      --set learn.cycles=2 --set learn.eval_seeds=[107,3188] --set learn.eval_episodes=5 ;;
    door) run door tasks/door.task ;;
    pick_place) run pick_place tasks/pick_place.task ;;
    door_full) run door_full tasks/door_paper.task ;;
    pick_place_full) run pick_place_full tasks/pick_place_paper.task ;;
    *) echo "unknown row $1" >&2; exit 2 ;;
  esac
}
if [ $# -eq 0 ]; then
  for r in frozenlake4x4 panda_reach frozenlake8x8 pick_place_short door_short; do row "$r"; done
else
  for r in "$@"; do row "$r"; done
fi
