#!/bin/sh
# The re-id table of docs/training.md (paper Table 4) through `cuetrack reid-eval`:
# CUHK03 classic (pair-1 part of the 20 test splits, rank-1/5/10 averaged over the splits),
# CUHK03-NP pair 1 (rank-1, mAP) and the validation tracking sequences' ground-truth crops
# (rank-1/5/10, mAP), for the project CNN, the colour histogram and OSNet x0.25.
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

echo "| features | classic r1 | classic r5 | classic r10 | NP r1 | NP mAP | TUD-Campus r1 / r5 / mAP | PETS09-S3MF1 r1 / r5 / mAP |"
echo "|---|---|---|---|---|---|---|---|"
for f in $feats; do
  classic=$(for s in "$folders"/cuhk03-classic/split_*; do run "$f" "$s/probe" "$s/gallery"; done |
            awk '{a += $1; b += $2; c += $3; ms += $6; n += 1} END {printf "%.1f %.1f %.1f %d %.2f", a / n, b / n, c / n, n, ms / n}')
  np=$(run "$f" "$folders/cuhk03-np-pair1/query" "$folders/cuhk03-np-pair1/gallery")
  tud=$(run "$f" "$folders/val-tracks/TUD-Campus/probe" "$folders/val-tracks/TUD-Campus/gallery")
  pets=$(run "$f" "$folders/val-tracks/PETS09-S3MF1/probe" "$folders/val-tracks/PETS09-S3MF1/gallery")
  echo "$classic|$np|$tud|$pets" | awk -F'|' -v n="$(name "$f")" '{
    split($1, c, " "); split($2, p, " "); split($3, t, " "); split($4, q, " ");
    printf "| %s | %s | %s | %s | %s | %s | %s / %s / %s | %s / %s / %s |\n", n, c[1], c[2], c[3], p[1], p[5],
           t[1], t[2], t[5], q[1], q[2], q[5] }'
done
