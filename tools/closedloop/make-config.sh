#!/bin/sh
# make-config.sh MODE REDUCTION BELIEF TRAJECTORY [BASE] > run.yaml
# The configuration of one closed-loop run: config/closedloop/closedloop.yaml with its
# three per-run lines (model.reduction, control.mode, control.payload) and the pose file
# replaced; delta-closedloop sim does the same in C++.
set -eu
mode=$1 red=$2 belief=$3 traj=$4
base=${5:-$(dirname "$0")/../../config/closedloop/closedloop.yaml}
sed -e "s|^  reduction: .*|  reduction: $red|" \
    -e "s|^  mode: .*|  mode: $mode|" \
    -e "s|^  payload: .*|  payload: $belief|" \
    -e "s|^  file: .*|  file: \"$traj\"|" "$base"
