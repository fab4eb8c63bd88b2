#!/bin/sh
# The re-id table of docs/training.md (paper Table 4) through `cuetrack reid-eval`: CMC rank-1/5/10/20
# and mAP on CUHK03 classic (the pair-1 part of the classic test set kept out of training, 10 single-shot
# draws averaged), CUHK03-NP pair 1, the held-out PRID 2011 single shot and the validation tracking
# sequences' ground-truth crops, for the project CNN, the colour histogram and OSNet x0.25.
#
#   /usr/bin/python3 -m training.reid_folders --out /tmp/reid-folders     # folders, outside the repo
#   training/tools/reid_table.sh BUILD_DIR /tmp/reid-folders [MODEL.onnx]  # prints a markdown table
#
# MODEL defaults to models/appearance_cnn_b1.onnx. OSNet is read from $CUETRACK_SHARED/models
# (default /work/shared); its rows are skipped when the file is absent. REID_FEATURES=cnn (or
# "cnn hist", ...) limits the rows.
set -eu
build=$1
folders=$2
here=$(cd "$(dirname "$0")/../.." && pwd)
model=${3:-$here/models/appearance_cnn_b1.onnx}
shared=${CUETRACK_SHARED:-/work/shared}
osnet=$shared/models/osnet_x0_25_msmt17.onnx
bin=$build/bin/cuetrack
[ -x "$bin" ] || bin=$build/cuetrack
[ -x "$bin" ] || { echo "no cuetrack binary in $build" >&2; exit 1; }

# one run -> "r1 r5 r10 r20 mAP ms_per_image" (wall ms, not reported: see docs/learned-model.md for speed)
run() {  # feature probe gallery
  case $1 in
    cnn) set -- "$2" "$3" --features cnn --model "$model" ;;
    hist) set -- "$2" "$3" --features histogram ;;
    osnet) set -- "$2" "$3" --features cnn --model "$osnet" --input-width 128 --input-height 256 \
             --scale 0.00392156862745098 --mean 0.485 0.456 0.406 --std 0.229 0.224 0.225 ;;
  esac
  p=$1 g=$2; shift 2
  "$bin" reid-eval --probe "$p" --gallery "$g" "$@" |
    awk '/ms per image/ {for (i = 1; i <= NF; ++i) if ($i == "ms") ms = $(i - 1)}
         /^rank-1/ {print $2, $4, $6, $8, $10, ms}'
}

feats="cnn hist"
[ -f "$osnet" ] && feats="$feats osnet"
feats=${REID_FEATURES:-$feats}  # e.g. REID_FEATURES=cnn for the project CNN's row only
name() { case $1 in cnn) echo "project CNN ($(basename "$model"))" ;; hist) echo "colour histogram" ;; osnet) echo "OSNet x0.25 (MSMT17)" ;; esac; }

# one row: dataset, features, r1 r5 r10 r20 mAP (several runs are averaged)
row() {  # label feature then "probe gallery" pairs
  label=$1 f=$2; shift 2
  while [ $# -ge 2 ]; do run "$f" "$1" "$2"; shift 2; done |
    awk -v d="$label" -v n="$(name "$f")" '{for (i = 1; i <= 5; ++i) s[i] += $i; k += 1}
      END {printf "| %s | %s | %.1f | %.1f | %.1f | %.1f | %.1f |\n", d, n, s[1] / k, s[2] / k, s[3] / k, s[4] / k, s[5] / k}'
}

echo "| data | features | rank-1 | rank-5 | rank-10 | rank-20 | mAP |"
echo "|---|---|---|---|---|---|---|"
classic=$(for s in "$folders"/cuhk03-classic/draw_*; do printf '%s %s ' "$s/probe" "$s/gallery"; done)
for f in $feats; do
  # shellcheck disable=SC2086  # the folder list is word-split on purpose (no spaces in it)
  row "CUHK03 classic (62 persons, 10 draws)" "$f" $classic
done
for f in $feats; do row "CUHK03-NP pair 1" "$f" "$folders/cuhk03-np-pair1/query" "$folders/cuhk03-np-pair1/gallery"; done
for f in $feats; do row "PRID 2011 (held out: 200 probes, 749 gallery)" "$f" "$folders/prid/probe" "$folders/prid/gallery"; done
for seq in TUD-Campus PETS09-S3MF1; do
  for f in $feats; do row "$seq gt crops" "$f" "$folders/val-tracks/$seq/probe" "$folders/val-tracks/$seq/gallery"; done
done
