"""Locate the UR5 description shipped by ``example-robot-data`` and write PyBullet-ready
copies of URDF files (``package://`` mesh URIs rewritten to absolute paths) into a cache dir.

The cache dir is ``$CHARGEHAND_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/chargehand``
(default ``~/.cache/chargehand``), with a fallback to the system temp dir when that is not
writable. Files are named by a hash of their content and written atomically, so parallel
processes can share the cache.
"""

from __future__ import annotations

import hashlib
import os
import re
import site
import sys
import tempfile
from functools import lru_cache
from pathlib import Path

from hardware.errors import ConfigError

UR5_URDF_RELPATH = "robots/ur_description/urdf/ur5_robot.urdf"
_ERD = "example-robot-data"


def _candidate_share_dirs() -> list[Path]:
    roots: list[str] = []
    roots.extend(site.getsitepackages() if hasattr(site, "getsitepackages") else [])
    roots.append(site.getusersitepackages())
    roots.extend(p for p in sys.path if p)
    out: list[Path] = []
    for root in roots:
        share = Path(root) / "cmeel.prefix" / "share"
        if share not in out:
            out.append(share)
    env = os.environ.get("EXAMPLE_ROBOT_DATA_SHARE")
    if env:
        out.insert(0, Path(env))
    out.append(Path(sys.prefix) / "share")
    out.append(Path("/opt/openrobots/share"))
    return out


@lru_cache(maxsize=1)
def robot_data_share_dir() -> Path:
    """The ``share`` folder that contains ``example-robot-data/`` (set ``ROS_PACKAGE_PATH``
    to it to resolve the original ``package://`` URIs, e.g. in Rerun).

    Raises ConfigError when example-robot-data is not installed."""
    tried = _candidate_share_dirs()
    for share in tried:
        if (share / _ERD / UR5_URDF_RELPATH).is_file():
            return share
    raise ConfigError(
        f"expected the UR5 description {_ERD}/{UR5_URDF_RELPATH} from the example-robot-data "
        f"package under one of {[str(p) for p in tried]}, found none; "
        "install it with `pip install example-robot-data`"
    )


def ur5_urdf_path() -> Path:
    """Path of the original UR5 URDF (``package://`` mesh URIs; fine for pinocchio)."""
    return robot_data_share_dir() / _ERD / UR5_URDF_RELPATH


def cache_dir() -> Path:
    """Writable cache dir for generated URDFs, meshes and textures (created if missing)."""
    env = os.environ.get("CHARGEHAND_CACHE_DIR")
    base = Path(env) if env else Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache"))
    path = base / "chargehand" if not env else base
    for candidate in (path, Path(tempfile.gettempdir()) / "chargehand-cache"):
        try:
            candidate.mkdir(parents=True, exist_ok=True)
            if os.access(candidate, os.W_OK):
                return candidate
        except OSError:
            continue
    raise ConfigError(f"expected a writable cache dir at {path} or in the temp dir, found none")


def resolve_package_uris(urdf_text: str) -> str:
    """Rewrite ``package://<pkg>/...`` URIs to absolute paths under the robot-data share dir."""
    share = robot_data_share_dir()
    return re.sub(r"package://([^\"'<> ]+)", lambda m: str(share / m.group(1)), urdf_text)


def write_cached(name_stem: str, suffix: str, data: bytes) -> Path:
    """Write ``data`` to ``<cache>/<name_stem>-<hash><suffix>`` atomically unless it already
    exists there; return the path."""
    digest = hashlib.sha1(data).hexdigest()[:12]
    path = cache_dir() / f"{name_stem}-{digest}{suffix}"
    if not path.exists():
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=suffix)
        os.fchmod(fd, 0o644)
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.replace(tmp, path)
    return path


def ur5_urdf_text_resolved() -> str:
    """The UR5 URDF text with mesh URIs rewritten to absolute paths."""
    return resolve_package_uris(ur5_urdf_path().read_text())


def ur5_urdf_for_pybullet() -> Path:
    """Cached copy of the UR5 URDF with absolute mesh paths (PyBullet-ready)."""
    return write_cached("ur5_robot", ".urdf", ur5_urdf_text_resolved().encode())
