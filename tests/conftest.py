import os
import sys
from pathlib import Path

# The helpers in tests/ (published.py) are importable from every test folder.
sys.path.insert(0, str(Path(__file__).parent))
os.environ.setdefault("MPLBACKEND", "Agg")
