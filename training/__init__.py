"""cuetrack training package (see docs/training.md).

OpenBLAS threads are pinned to 1 before numpy/torch load: the matrices here are
tiny, and BLAS worker threads only fight torch's own threads on 2 cores."""
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
