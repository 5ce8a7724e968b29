#!/usr/bin/env bash
# The sweeps behind docs/results.md, "Baselines and ablations": every variant × 5 seeds at
# the results budget and at a small one, on a local Ray (`--address` for a cluster:
# SWEEP_ARGS="--address HOST:6379 --cpus-per-trial 1"). Each goes to sweeps/results/NAME/;
# a killed sweep goes on where it stopped when this script runs again (--resume). Then
# benches/results_page.py rebuilds the tables and plots of docs/results.md from the
# sweep.json files. `make results` runs all of it.
#
#   sweep                 trials        expect (2 vCPU; 1 CPU/trial, 2 at a time)
#   frozenlake4x4         8 var × 5     ~10 min  (one trial 12 s + evaluation)
#   frozenlake4x4_small   8 var × 5     ~5 min   (4 000 steps)
#   frozenlake8x8         8 var × 5     ~40 min  (one trial ~60 s; GAIL/AIRL longer)
#   frozenlake8x8_small   8 var × 5     ~10 min  (20 000 steps)
#   panda_reach           7 var × 5     ~70 min  (one SAC+HER trial ~110 s at 10 000 steps)
#   panda_reach_small     7 var × 5     ~20 min  (2 000 steps)
#   panda_reach_demo_buffer_small  3 var × 5  ~40 min on 1 core (demo_buffer off / prefill / symmetric, 2 000 steps)
#   door, pick_place      see docs/results.md: days per seed at the paper's budget
#
# Disk: every trial keeps its last cycle's replay buffer and reward tape, so that it can be
# extended with `stlc run --resume`: ≈ 230 MB a PandaReach trial, ≈ 20 GB for the three
# PandaReach sweeps, ≈ 0.3 GB for all of FrozenLake. Ray spills objects under /tmp/ray.
set -euo pipefail
cd "$(dirname "$0")/.."
STLC=${STLC:-.venv/bin/stlc}
SEEDS=${SEEDS:-0-4}
read -r -a EXTRA <<< "${SWEEP_ARGS:-}"

# The variants every task gets: AL-STL as the task says, the RL baseline on the
# environment's reward, behaviour cloning, and the AL-STL ablations.
common() {
  printf "%s\n" --variant "alstl:"
  printf "%s\n" --variant "no_bonus:learn.pga_bonus=0"
  printf "%s\n" --variant "constant:reward.source=constant"
  printf "%s\n" --variant "neither:reward.source=constant,learn.pga_bonus=0"
  printf "%s\n" --variant "raw_inputs:reward.features=inputs"
}
lake() {
  common
  printf "%s\n" --variant "env_reward:reward.source=env_sparse"
  printf "%s\n" --variant "merge:learn.frontier=merge(mean)"
  printf "%s\n" --variant "bc:learn.algo=bc"
  if "${PYTHON:-.venv/bin/python}" -c "import imitation" 2>/dev/null; then
    printf "%s\n" --variant "gail:learn.algo=gail"
    printf "%s\n" --variant "airl:learn.algo=airl"
  fi
}
reach() {
  common
  printf "%s\n" --variant "env_dense:reward.source=env_dense"
  printf "%s\n" --variant "env_sparse:reward.source=env_sparse"
  printf "%s\n" --variant "replace:learn.frontier=replace"
  printf "%s\n" --variant "bc:learn.algo=bc,learn.her=false"
}
# Door and Pick-and-Place put the demonstrations in the replay buffer; the environment-
# reward baseline cannot (they carry no environment reward: E0069), so it is plain TQC.
robot() {
  common
  printf "%s\n" --variant "env_dense:reward.source=env_dense,learn.demo_buffer=off"
  printf "%s\n" --variant "no_demo_buffer:learn.demo_buffer=off"
}
# Where the demonstrations go: nowhere (the paper), once into the replay buffer, or half
# of every minibatch (symmetric sampling).
demo_buffers() {
  printf "%s\n" --variant "off:learn.demo_buffer=off"
  printf "%s\n" --variant "prefill:learn.demo_buffer=prefill"
  printf "%s\n" --variant "symmetric:learn.demo_buffer=symmetric"
}
sweep() {
  local name=$1 task=$2 variants=$3; shift 3
  local out="sweeps/results/$name" args=()
  # A sweep started before goes on with its own plan (variants and all).
  if [ -f "$out/plan.json" ]; then args=(--resume); else mapfile -t args < <($variants); fi
  "$STLC" sweep "$task" --out "$out" --seeds "$SEEDS" "${args[@]}" "$@" "${EXTRA[@]}"
}
one() {
  case $1 in
    frozenlake4x4) sweep frozenlake4x4 tasks/frozenlake4x4.task lake ;;
    frozenlake4x4_small) sweep frozenlake4x4_small tasks/frozenlake4x4.task lake --set learn.timesteps=4000 --set learn.cycles=2 ;;
    frozenlake8x8) sweep frozenlake8x8 tasks/frozenlake8x8.task lake ;;
    frozenlake8x8_small) sweep frozenlake8x8_small tasks/frozenlake8x8.task lake --set learn.timesteps=20000 --set learn.cycles=2 ;;
    panda_reach) sweep panda_reach tasks/panda_reach.task reach --set learn.timesteps=10000 ;;
    panda_reach_small) sweep panda_reach_small tasks/panda_reach.task reach --set learn.timesteps=2000 --set learn.cycles=2 ;;
    panda_reach_demo_buffer_small) sweep panda_reach_demo_buffer_small tasks/panda_reach.task demo_buffers --set learn.timesteps=2000 --set learn.cycles=2 ;;
    door) sweep door tasks/door.task robot ;;
    pick_place) sweep pick_place tasks/pick_place.task robot ;;
    *) echo "unknown sweep $1" >&2; exit 2 ;;
  esac
}
if [ $# -eq 0 ]; then
  for s in frozenlake4x4_small frozenlake4x4 frozenlake8x8_small frozenlake8x8 panda_reach_small panda_reach panda_reach_demo_buffer_small; do one "$s"; done
else
  for s in "$@"; do one "$s"; done
fi
"${PYTHON:-.venv/bin/python}" benches/results_page.py sweeps/results
