"""Run every benchmark on demand (not part of the tests); each writes benchmarks/reports/<name>.md.

    python benchmarks/run.py [numeric analytic optimize scan search window mainjob porkchop porkchop3d prepare store]

porkchop_map (a full 100 x 100 map, about 1.4 h of two cores) runs only when named.
"""
import runpy
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ALL = ["numeric", "analytic", "optimize", "scan", "search", "window", "mainjob", "porkchop", "porkchop3d", "prepare", "store"]

if __name__ == "__main__":
    names = sys.argv[1:] or ALL
    for name in names:
        print(f"== bench_{name}.py", flush=True)
        sys.argv = [str(HERE / f"bench_{name}.py")]
        runpy.run_path(str(HERE / f"bench_{name}.py"), run_name="__main__")
