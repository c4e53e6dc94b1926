import os

# ft's linear algebra is small (the mode fit's SVDs, once a second): OpenBLAS's worker threads would only spin on
# the cell's 2 cores (measured: 6-10 % of a core). Set before anything imports numpy; an explicit count is kept.
if not os.environ.get("OPENBLAS_NUM_THREADS"):
    os.environ["OPENBLAS_NUM_THREADS"] = "1"

from services.common.service import cli  # noqa: E402
from services.ft.service import main  # noqa: E402

cli("ft", main)
