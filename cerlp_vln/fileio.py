"""Small file helpers: output paths checked before the work starts, results written atomically
(a crash or Ctrl-C never leaves half a file), and a strict loader for ``.npy`` images."""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import math
import os
import tempfile
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from cerlp_vln.errors import InputError, first_line


def umask() -> int:
    """The process's umask (Linux reports it in /proc; elsewhere set-and-restore)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _probe_writable(folder: Path, where: str) -> None:
    """Create and remove a file in ``folder``: the only check that also sees read-only mounts
    and permissions that ``os.access`` misreports (root, ACLs)."""
    try:
        fd, tmp = tempfile.mkstemp(prefix=".cerlp-vln-probe.", dir=folder)
    except OSError as exc:
        raise InputError(f"{where}: cannot write in {folder} ({exc.strerror or exc})") from None
    os.close(fd)
    os.unlink(tmp)


def _nearest_existing(path: Path) -> Path:
    p = path.absolute()
    while not os.path.lexists(p) and p != p.parent:
        p = p.parent
    return p


def _check_folder_can_hold(folder: Path, where: str) -> None:
    """``folder`` exists as a writable folder, or can be created (its nearest existing
    ancestor is a writable folder)."""
    base = _nearest_existing(folder)
    if not base.is_dir():
        raise InputError(f"{where}: {base} is not a folder")
    _probe_writable(base, where)


# Linux (and most file systems): a name of more than 255 bytes, a path of more than 4095.
NAME_MAX_BYTES = 255
PATH_MAX_BYTES = 4095


def check_name_lengths(path: str | Path, where: str) -> None:
    """Refuse a path the system would refuse for its length (ENAMETOOLONG), before the work
    whose result it was to hold: every component within 255 bytes, the whole within 4095."""
    encoded = os.fsencode(Path(path))
    if len(encoded) > PATH_MAX_BYTES:
        raise InputError(f"{where[:80]}...: path of {len(encoded)} bytes, longer than the {PATH_MAX_BYTES} "
                         "the system takes")
    for part in encoded.split(b"/"):
        if len(part) > NAME_MAX_BYTES:
            raise InputError(f"{where[:80]}...: a name of {len(part)} bytes in it, longer than the "
                             f"{NAME_MAX_BYTES} a file system takes")


def check_output_file(path: str | Path, option: str) -> Path:
    """Refuse, before any work, an output file that could not be written: a folder, a file
    under something that is not a folder, a folder without write permission."""
    path = Path(path)
    where = f"{option} {path}"
    check_name_lengths(path, where)
    if str(path) in ("", "."):
        raise InputError(f"{option}: give a file name")
    if path.is_dir():
        raise InputError(f"{where}: is a folder; give a file name")
    if os.path.lexists(path) and not path.is_file():
        raise InputError(f"{where}: exists and is not a regular file")
    _check_folder_can_hold(path.parent, where)
    return path


PICTURE_SUFFIXES = (".png", ".jpg", ".jpeg", ".pdf", ".svg")


def check_picture_file(path: str | Path, option: str) -> Path:
    """``check_output_file`` for a picture: its suffix must name a format the plots can write
    (matplotlib picks the format from it, and a missing one would silently become .png)."""
    path = check_output_file(path, option)
    if path.suffix.lower() not in PICTURE_SUFFIXES:
        raise InputError(f"{option} {path}: a picture's name ends in {', '.join(PICTURE_SUFFIXES)}")
    return path


def check_output_dir(path: str | Path, option: str) -> Path:
    """Refuse, before any work, an output folder that exists as a file or cannot be written."""
    path = Path(path)
    where = f"{option} {path}"
    check_name_lengths(path, where)
    if os.path.lexists(path) and not path.is_dir():
        raise InputError(f"{where}: exists and is not a folder")
    _check_folder_can_hold(path, where)
    return path


@dataclass(frozen=True)
class Output:
    """One output of a command, for ``check_outputs_apart``: a file, or a folder and the names
    the command writes in it (``index.html``, ``results.json``, ...)."""

    option: str
    path: Path
    folder: bool = False
    writes: tuple[str, ...] = ()

    def claims(self) -> list[Path]:
        """The paths this output writes: the file itself, or the folder's own names."""
        here = self.path.resolve()
        return [here / name for name in self.writes] if self.folder else [here]


def _clash(a: Output, b: Output) -> str | None:
    """Why ``a`` and ``b`` cannot both be written, or None."""
    pa, pb = a.path.resolve(), b.path.resolve()
    if pa == pb:
        return "are the same path"
    for first, second in ((a, b), (b, a)):
        inner = second.path.resolve()
        if not first.folder and first.path.resolve() in inner.parents:
            return f"{second.option} would lie inside the file {first.option} writes"
        if inner in first.claims():
            return f"{first.option} writes {inner.name} there itself"
    return None


def check_outputs_apart(outputs: list[Output]) -> None:
    """Refuse, before any work, two outputs that would overwrite each other (``--json X --report X``,
    ``--json F --plot F``, a file where a report writes its own): one names both options."""
    for i, a in enumerate(outputs):
        for b in outputs[i + 1:]:
            why = _clash(a, b)
            if why:
                raise InputError(f"{a.option} {a.path} and {b.option} {b.path}: {why}; give them different paths")


@contextlib.contextmanager
def exclusive_use(path: Path, option: str) -> Iterator[None]:
    """Hold ``path`` for this process alone while the block runs (``fcntl.flock`` on a sibling
    ``.NAME.lock``, removed at the end): a second process gets an InputError at once, so two runs
    never interleave their lines in one file. The lock file, not ``path``, is locked, so the
    second process neither creates nor truncates ``path``."""
    lock = path.with_name(f".{path.name}.lock")
    lock.parent.mkdir(parents=True, exist_ok=True)
    fd = _lock_fd(lock, f"{option} {path}")
    try:
        yield
    finally:
        lock.unlink(missing_ok=True)
        os.close(fd)


def _lock_fd(lock: Path, where: str) -> int:
    """An open, exclusively locked descriptor of ``lock``, whose path names that very file."""
    while True:
        fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            raise InputError(f"{where}: in use by another run (it holds {lock}); wait for it to end "
                             "or write elsewhere") from None
        # The holder before us may have removed the file between our open and our lock: then a
        # third process could lock a new file of that name, so lock the one that is there now.
        try:
            if os.stat(lock).st_ino == os.fstat(fd).st_ino:
                return fd
        except FileNotFoundError:
            pass
        os.close(fd)


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file in the same folder, then rename.

    The file gets the mode an ordinary ``open`` would give it (0666 less the umask), not the
    0600 of ``tempfile``.
    """
    path = Path(path)
    if path.is_dir():
        raise IsADirectoryError(errno.EISDIR, "is a folder, not a file", str(path))
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        os.fchmod(fd, 0o666 & ~umask())
        with os.fdopen(fd, "w") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def atomic_write_json(path: str | Path, obj: Any) -> Path:
    return atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=False) + "\n")


def read_json_file(path: Path, max_bytes: int, what: str, error: type[Exception] = InputError) -> Any:
    """A JSON file a user may have been handed, its size checked before it is read: ``error`` names
    the file when it is larger than ``max_bytes`` (then it is no ``what``) or not valid JSON."""
    size = path.stat().st_size
    if size > max_bytes:
        raise error(f"{path}: {size:,} bytes, not a {what}")
    try:
        return json.loads(path.read_bytes())
    except (ValueError, RecursionError) as exc:
        raise error(f"{path}: not valid JSON ({first_line(exc)})") from None


# An image of more pixels is refused from its header: decoded it would take gigabytes
# (20000 x 20000 x 3 bytes is 1.2 GB, from a 1.2 MB PNG of one colour).
MAX_IMAGE_PIXELS = 50_000_000
_PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
# JPEG start-of-frame markers (C0-CF but DHT C4, JPG C8, DAC CC) carry the height and width.
_JPEG_SOF = frozenset(range(0xC0, 0xD0)) - {0xC4, 0xC8, 0xCC}


def image_header_size(head: bytes) -> tuple[int, int] | None:
    """(width, height) from the first bytes of a PNG or JPEG file (64 KiB is plenty), or None
    for another format or a header that does not say; nothing is decoded."""
    if head.startswith(_PNG_MAGIC) and head[12:16] == b"IHDR" and len(head) >= 24:
        return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")
    if not head.startswith(b"\xff\xd8"):
        return None
    i = 2
    while i + 9 <= len(head):
        if head[i] != 0xFF:
            return None
        marker, length = head[i + 1], int.from_bytes(head[i + 2:i + 4], "big")
        if marker in _JPEG_SOF:
            return int.from_bytes(head[i + 7:i + 9], "big"), int.from_bytes(head[i + 5:i + 7], "big")
        i += 2 + length
    return None


MAX_IMAGE_FILE_BYTES = 256 * 1024 ** 2     # a 50 Mpx PNG compresses to far less


def decode_image(data: bytes | np.ndarray, where: str, max_pixels: int = MAX_IMAGE_PIXELS,
                 unchanged: bool = False) -> np.ndarray:
    """A PNG or JPEG in memory -> (H, W, 3) uint8 BGR (``unchanged``: its own channels and
    depth, e.g. a 16-bit depth PNG), refused by its header alone when it is another format or
    claims more than ``max_pixels`` (nothing is decoded then). OpenCV's own decoder messages
    are silenced: the refusal is our one line."""
    import cv2

    buf = np.frombuffer(data, np.uint8) if not isinstance(data, np.ndarray) else data.reshape(-1).view(np.uint8)
    size = image_header_size(buf[:65536].tobytes())
    if size is None:
        raise InputError(f"{where}: not a PNG or JPEG image")
    if size[0] * size[1] > max_pixels:
        raise InputError(f"{where}: an image of {size[0]} x {size[1]} pixels, more than the {max_pixels:,} this reads")
    level = cv2.utils.logging.getLogLevel()
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)
    try:
        flags = cv2.IMREAD_UNCHANGED if unchanged else cv2.IMREAD_COLOR
        image = cv2.imdecode(buf, flags) if size[0] * size[1] else None
    finally:
        cv2.utils.logging.setLogLevel(level)
    if image is None:
        raise InputError(f"{where}: a damaged or truncated image ({size[0]} x {size[1]} by its header)")
    return image


def read_image(path: str | Path, what: str) -> np.ndarray:
    """``decode_image`` of a file, whose size is checked before it is read."""
    path = Path(path)
    where = f"{what} {path}"
    try:
        with path.open("rb") as f:
            n = os.fstat(f.fileno()).st_size
            if n > MAX_IMAGE_FILE_BYTES:
                raise InputError(f"{where}: {n:,} bytes, more than an image this reads ({MAX_IMAGE_FILE_BYTES:,})")
            data = f.read()
    except OSError as exc:
        raise InputError(f"{where}: cannot be read ({exc.strerror or exc})") from None
    return decode_image(data, where)


_NPY_MAGIC = b"\x93NUMPY"
_ZIP_MAGIC = b"PK\x03\x04"


def load_npy(path: str | Path, what: str, check=None) -> np.ndarray:
    """A ``.npy`` array, strictly: every refusal names the file (an empty file, an ``.npz`` or
    any other file under a ``.npy`` name, a malformed or truncated array, object arrays).

    The header is checked against the file size before any data is read, so a forged shape
    cannot make the loader allocate more than the file holds. ``check(dtype, shape, where)``
    may refuse the array from its header alone (before the data is read).
    """
    path = Path(path)
    where = f"{what} {path}"
    if path.is_dir():
        raise InputError(f"{where}: is a folder, not a .npy file")
    if not path.is_file():
        raise InputError(f"{where}: file not found")
    try:
        with path.open("rb") as f:
            size = os.fstat(f.fileno()).st_size
            head = f.read(len(_NPY_MAGIC))
            if not head:
                raise InputError(f"{where}: empty file (0 bytes)")
            if head != _NPY_MAGIC:
                if head.startswith(_ZIP_MAGIC):
                    raise InputError(f"{where}: an .npz archive (np.savez), not a .npy array (np.save)")
                raise InputError(f"{where}: not a .npy file (no NumPy header)")
            f.seek(0)
            shape, fortran, dtype = _read_npy_header(f, where)
            if check is not None:
                check(dtype, tuple(shape), where)
            expected = math.prod(shape) * dtype.itemsize
            available = size - f.tell()
            if available < expected:
                raise InputError(f"{where}: truncated: its header says {dtype} {tuple(shape)} ({expected} bytes), "
                                 f"the file holds {available}")
            if available > expected:
                raise InputError(f"{where}: {available - expected} bytes after the {dtype} {tuple(shape)} array: "
                                 "not a file written by np.save")
            data = f.read(expected)
    except OSError as exc:
        raise InputError(f"{where}: cannot be read ({exc.strerror or exc})") from None
    return np.frombuffer(data, dtype=dtype).reshape(shape, order="F" if fortran else "C")


def _read_npy_header(f, where: str) -> tuple[tuple[int, ...], bool, np.dtype]:
    """(shape, fortran order, dtype) from the header at ``f``'s position; object arrays refused."""
    try:
        version = np.lib.format.read_magic(f)
        read_header = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                       else np.lib.format.read_array_header_2_0)
        shape, fortran, dtype = read_header(f)
    except Exception as exc:  # noqa: BLE001 (numpy's header parser raises whatever its tokenizer does)
        raise InputError(f"{where}: malformed .npy header ({' '.join(str(exc).split())})") from None
    if dtype.hasobject:
        raise InputError(f"{where}: holds Python objects (dtype {dtype}), not numbers")
    return tuple(shape), fortran, dtype


def npz_headers(path: str | Path, what: str) -> dict[str, tuple[np.dtype, tuple[int, ...]]]:
    """{name: (dtype, shape)} of the arrays of an ``.npz`` archive (np.savez), from their headers
    alone: no data is read. Refusals as ``load_npz``'s."""
    with _open_npz(path, what) as (archive, where):
        return {name: (dtype, shape) for name, (dtype, shape, _, _) in _npz_members(archive, where).items()}


def load_npz(path: str | Path, what: str, check) -> dict[str, np.ndarray]:
    """The arrays of an ``.npz`` archive (np.savez), strictly, as ``load_npy`` reads one array.

    Every member's header is read first and ``check({name: (dtype, shape)}, where)`` sees them
    all before any data is read, so a forged shape cannot make the loader allocate beyond what
    ``check`` allows; a member must hold exactly the bytes its header says. No pickles (object
    arrays are refused), and every refusal names the file (and the member).
    """
    with _open_npz(path, what) as (archive, where):
        members = _npz_members(archive, where)
        check({name: (dtype, shape) for name, (dtype, shape, _, _) in members.items()}, where)
        return {name: _read_npz_member(archive, name, *members[name], f"{where} [{name}]") for name in members}


@contextlib.contextmanager
def _open_npz(path: str | Path, what: str):
    path = Path(path)
    where = f"{what} {path}"
    if not path.is_file():
        raise InputError(f"{where}: {'is a folder' if path.is_dir() else 'file not found'}, not an .npz archive")
    try:
        with zipfile.ZipFile(path) as archive:
            yield archive, where
    except (zipfile.BadZipFile, zlib.error, EOFError, OSError) as exc:
        raise InputError(f"{where}: not a readable .npz archive ({' '.join(str(exc).split())})") from None


def _npz_members(archive: zipfile.ZipFile, where: str) -> dict[str, tuple[np.dtype, tuple[int, ...], bool, int]]:
    """{name: (dtype, shape, fortran order, bytes after the header)} of every member."""
    members = {}
    for info in archive.infolist():
        if not info.filename.endswith(".npy"):
            raise InputError(f"{where}: member {info.filename!r} is not an array: not a file of np.savez")
        with archive.open(info) as f:
            shape, fortran, dtype = _read_npy_header(f, f"{where} [{info.filename}]")
            members[info.filename[:-4]] = (dtype, shape, fortran, info.file_size - f.tell())
    return members


def _read_npz_member(archive: zipfile.ZipFile, name: str, dtype: np.dtype, shape: tuple[int, ...], fortran: bool,
                     available: int, where: str) -> np.ndarray:
    expected = math.prod(shape) * dtype.itemsize
    if available != expected:
        raise InputError(f"{where}: its header says {dtype} {shape} ({expected} bytes), the member holds {available}")
    with archive.open(f"{name}.npy") as f:
        _read_npy_header(f, where)
        data = f.read(expected)
    if len(data) != expected:
        raise InputError(f"{where}: truncated: {len(data)} of the {expected} bytes its header says")
    return np.frombuffer(data, dtype=dtype).reshape(shape, order="F" if fortran else "C")


def load_image_npy(path: str | Path, what: str) -> np.ndarray:
    """A real-valued (H, W) ``.npy`` (a depth or relative-depth image) as float32.

    ``load_npy``'s refusals, and structured / boolean / complex / string arrays, anything but
    two dimensions of at least one pixel. Values beyond float32 become infinite (invalid
    pixels downstream, like NaN and <= 0).
    """
    arr = load_npy(path, what, _check_image_dtype_shape)
    with np.errstate(over="ignore", invalid="ignore"):
        return arr.astype(np.float32)


def _check_image_dtype_shape(dtype: np.dtype, shape: tuple[int, ...], where: str) -> None:
    if dtype.hasobject or dtype.fields is not None or dtype.subdtype is not None:
        raise InputError(f"{where}: must be a plain numeric array, got dtype {dtype}")
    if np.issubdtype(dtype, np.complexfloating):
        raise InputError(f"{where}: complex-valued ({dtype}); depth is real: save its real part (or abs)")
    if not (np.issubdtype(dtype, np.integer) or np.issubdtype(dtype, np.floating)) or dtype == np.bool_:
        raise InputError(f"{where}: must be an integer or floating-point array, got dtype {dtype}")
    if len(shape) != 2 or min(shape) < 1:
        raise InputError(f"{where}: must be an (H, W) image of at least one pixel, got shape {tuple(shape)}")
    if shape[0] * shape[1] > MAX_IMAGE_PIXELS:
        raise InputError(f"{where}: an image of {shape[1]} x {shape[0]} pixels, more than the {MAX_IMAGE_PIXELS:,} "
                         "this reads")
