#!/usr/bin/env bash
# CI smoke of the training pipeline: a tiny subset, one epoch of every
# network, every export, then the numpy reference forward pass against the
# exported golden files and the training unit tests. Exit 77 = skipped
# (torch not installed; `CUETRACK_WITH_TRAINING=1 scripts/setup.sh`).
set -euo pipefail
cd "$(dirname "$0")/../.."
/usr/bin/python3 -c "import torch, onnx" 2>/dev/null || { echo "skip: python3-torch / python3-onnx not installed"; exit 77; }
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
export CUETRACK_TRAIN_CACHE="$out/cache" CUETRACK_TEACHER_CACHE="$out/teacher"
# --docs: the training curves (docs/training_curves.png in a full run) go to a scratch folder.
mkdir -p "$out/docs"
/usr/bin/python3 -m training.train_all --smoke --out "$out/models" --docs "$out/docs"
[ -s "$out/docs/training_curves.png" ] || { echo "FAIL: no training_curves.png from --docs"; exit 1; }
/usr/bin/python3 -m training.reference "$out/models"
/usr/bin/python3 tests/training/test_training.py
