"""The command line: a thin layer over the library.

Each command lives in its own module here and imports only typer and the
standard library at import time, so ``isocorrect --help`` starts fast; the
numerical libraries load inside the command when it runs.
"""

import os as _os

# The fits are many small linear-algebra problems, where a BLAS thread pool costs more
# than it gives (and batch workers would each start one per core). The command line runs
# BLAS on one thread unless the user's environment says otherwise; set before numpy loads.
for _name in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    _os.environ.setdefault(_name, "1")
