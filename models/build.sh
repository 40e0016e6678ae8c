#!/usr/bin/env bash
# Rebuilds the shipped detector models from scratch with the project's own pipeline: simulate,
# record, train, calibrate. Every step is seeded. models/arx-copre/ and models/g1-copre/ are the
# CoPRE models; models/arx-next/ and models/arx-dynamics/ the baselines the demos compare against.
# All three ARX models are built from one recording (about 216 000 windows for CoPRE, 210 000
# for NEXT, 214 000 for the dynamics baseline: the counts differ by each method's window
# length). On this project's 2-core machine the ARX CoPRE training took 31 minutes under load
# (27 epochs) and NEXT's 1.5-2 hours (36 epochs of about 2.5 minutes on two threads): two hours
# or more in all.
#
#   models/build.sh [WORK_DIR] [ROBOTS]   (default WORK_DIR: target/model-build; ROBOTS: "arx g1",
#                                          or one of them to rebuild only that robot's models)
#
# ARX L5 (simulated instance 7, the default of `copre sim record --seed`):
# - training data: the paper's protocol (train and validation roles) and 120 contact-free
#   episodes of each task (`tasks place --scene free`, `tasks insert-book --scene free`, seeds
#   41-160: the demos' transfers, approaches, stops, retreats and retries with nothing to touch);
# - threshold: the zero-alarm rule over the protocol's task-matched calibration runs and 40 more
#   contact-free episodes of each demo (seeds 1-40), so the demos' motions never raise an alarm.
#   The protocol's broad-motion calibration run is left out on purpose: its zero-alarm threshold
#   (about 1.4 N) is coarser than the 2 N that tips the demo's cup. A model meant for broad
#   motions is calibrated on them: `copre calibrate --model M --data DATA_FOLDER`.
# G1 right arm (instance 7): the paper's protocol (train and validation roles); threshold over its
# task-matched cross-fitting runs, which training never sees (the G1 protocol has no calibration
# role: the paper cross-fits its threshold).
set -euo pipefail
cd "$(dirname "$0")/.."
work=${1:-target/model-build}
robots=${2:-arx g1}
cargo build --release -p copre_tasks
copre=target/release/copre
tasks=target/release/tasks
rm -rf "$work"
mkdir -p "$work"

for r in $robots; do
  case $r in
    arx|g1) ;;
    *) echo "models/build.sh: unknown robot '$r' (expected arx, g1 or both)" >&2; exit 2 ;;
  esac
done

if [[ " $robots " == *" arx "* ]]; then
echo "== ARX L5"
arx=$work/arx
$copre sim record --robot arx --seed 7 --profile paper --out "$arx/protocol"
mkdir -p "$arx/free-train" "$arx/free-cal"
for s in $(seq 1 160); do
  if [ "$s" -le 40 ]; then dir=$arx/free-cal; else dir=$arx/free-train; fi
  $tasks place --scene free --detector none --seed "$s" \
    --mcap "$dir/place_s$(printf %03d "$s").mcap" > /dev/null 2>&1
  $tasks insert-book --scene free --detector none --seed "$s" \
    --mcap "$dir/insert_s$(printf %03d "$s").mcap" > /dev/null 2>&1
done
$copre train --data "$arx/protocol" "$arx/free-train" --out "$arx/model" --seed 7
$copre calibrate --model "$arx/model" --data "$arx"/protocol/calibration_task_*.mcap "$arx/free-cal"
# The baselines, trained on the same recordings as CoPRE under the same rule (up to 60 epochs,
# stopping after 10 without validation improvement) and calibrated on the same runs.
$copre train --method dynamics --data "$arx/protocol" "$arx/free-train" --out "$arx/dynamics"
$copre calibrate --model "$arx/dynamics" --data "$arx"/protocol/calibration_task_*.mcap "$arx/free-cal"
$copre train --method next --data "$arx/protocol" "$arx/free-train" --out "$arx/next" --seed 7
$copre calibrate --model "$arx/next" --data "$arx"/protocol/calibration_task_*.mcap "$arx/free-cal"

for b in dynamics next; do
  rm -rf "models/arx-$b"
  cp -r "$arx/$b" "models/arx-$b"
done
fi

if [[ " $robots " == *" g1 "* ]]; then
echo "== G1 right arm"
g1=$work/g1
$copre sim record --robot g1 --seed 7 --profile paper --out "$g1/protocol"
$copre train --data "$g1/protocol" --out "$g1/model" --seed 7
$copre calibrate --model "$g1/model" --data "$g1"/protocol/crossfit_task_*.mcap

fi

for m in $robots; do
  rm -rf "models/$m-copre"
  cp -r "$work/$m/model" "models/$m-copre"
done
echo "models written for: $robots"
