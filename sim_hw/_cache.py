"""Write generated model files (URDF) to a content-addressed cache; pybullet loads files only.

The directory is ``$TELEOP_SIM_CACHE`` if set, else ``<tempdir>/teleop_sim_hw``. File names
carry a hash of the content, and files are written atomically (temporary file + rename), so
several processes can generate the same model at once without reading a half-written file.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

__all__ = ["cache_dir", "cached_text_file"]


def cache_dir() -> Path:
    """The cache directory (created if missing)."""
    default = os.path.join(tempfile.gettempdir(), "teleop_sim_hw")
    path = Path(os.environ.get("TELEOP_SIM_CACHE") or default)
    path.mkdir(parents=True, exist_ok=True)
    return path


def cached_text_file(stem: str, text: str, suffix: str = ".urdf") -> str:
    """Path of a file holding ``text``, named ``<stem>_<hash><suffix>``; written if absent."""
    digest = hashlib.sha256(text.encode()).hexdigest()[:16]
    path = cache_dir() / f"{stem}_{digest}{suffix}"
    if not path.exists():
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{stem}_", suffix=suffix)
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, path)
    return str(path)
