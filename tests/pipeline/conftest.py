import sys
from pathlib import Path

# --import-mode=importlib leaves test folders off sys.path; the pipeline tests share small stage stand-ins.
sys.path.insert(0, str(Path(__file__).resolve().parent))
