"""Render a Rerun recording to a PNG without a display (headless native viewer).

``rerun X.rrd --headless --screenshot-to`` shoots after a fixed number of frames, before a larger
recording has loaded; the viewer's control API lets us load the file and wait for it instead.
Needs a Vulkan driver (Debian: ``mesa-vulkan-drivers``, see ``.ci/install-viewer.sh``).
"""

from __future__ import annotations

import os
import socket
import tempfile
import time
from pathlib import Path

from .errors import BlockflowError

#: where the Vulkan loader looks for drivers (ICD manifests), and the variables that override it
VULKAN_ICD_DIRS = ("/usr/share/vulkan/icd.d", "/etc/vulkan/icd.d", "/usr/local/share/vulkan/icd.d")
VULKAN_ICD_ENV = ("VK_ICD_FILENAMES", "VK_DRIVER_FILES", "VK_ADD_DRIVER_FILES")
NO_VULKAN = (
    "no Vulkan driver is installed (no ICD manifest in {dirs}); the headless viewer draws "
    "through Vulkan: install Debian's mesa-vulkan-drivers (.ci/install-viewer.sh)"
)


def vulkan_driver_present() -> bool:
    """Whether the Vulkan loader can find a driver (a CPU one such as Mesa's lavapipe will do).
    Without one the viewer falls back to OpenGL and panics at its first frame."""
    if any(os.environ.get(v) for v in VULKAN_ICD_ENV):
        return True
    return any(Path(d).is_dir() and any(Path(d).glob("*.json")) for d in VULKAN_ICD_DIRS)


def no_vulkan_message() -> str:
    return NO_VULKAN.format(dirs=", ".join(VULKAN_ICD_DIRS))


def screenshot(rrd: str | Path, png: str | Path, wait: float = 12.0) -> Path:
    """Load ``rrd`` in a headless viewer, give it ``wait`` seconds to draw, save ``png``."""
    rrd, png = Path(rrd), Path(png)
    if not rrd.is_file():
        raise BlockflowError(f"{rrd}: no such recording")
    if not vulkan_driver_present():
        raise BlockflowError(f"cannot take a screenshot: {no_vulkan_message()}")
    import rerun as rr

    from .rerun_export import viewer_executable

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    try:
        client = rr.Viewer.spawn(
            headless=True,
            port=port,
            hide_welcome_screen=True,
            executable_path=viewer_executable(),
        )
    except Exception as exc:  # the viewer binary reports graphics problems as plain errors
        raise BlockflowError(
            f"cannot start the headless viewer ({exc}); it needs a Vulkan driver: "
            "install Debian's mesa-vulkan-drivers (.ci/install-viewer.sh)"
        ) from None
    # the picture goes to a temporary file next to ``png``, which it replaces only once it is
    # there: an existing ``png`` survives a failed or interrupted shot
    fd, name = tempfile.mkstemp(prefix=f".{png.name}.", suffix=".png", dir=png.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        tmp.unlink()  # the viewer writes it; an empty file must not pass for a picture
        client.open(str(rrd.resolve()))
        time.sleep(wait)
        try:
            client.save_screenshot(str(tmp.resolve()))
        except Exception as exc:  # the viewer's own errors (rendering, timeouts) as plain ones
            raise BlockflowError(
                f"the headless viewer could not take the screenshot: {exc}"
            ) from None
        client.quit()
        client = None
        if not tmp.is_file() or tmp.stat().st_size == 0:
            raise BlockflowError(f"the headless viewer wrote no screenshot to {png}")
        os.chmod(tmp, 0o644)
        os.replace(tmp, png)
    finally:
        if client is not None:
            client.quit()
        tmp.unlink(missing_ok=True)
    return png
