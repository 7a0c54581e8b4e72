"""`python -m drive_study.sweep`: design sweeps on Dask (see `--help`)."""
import sys

from .cli import main

if __name__ == "__main__":
    sys.exit(main())
