"""Reading kerf's versioned JSON formats and writing outputs atomically.

Every reader goes through `read_format`, so a missing file, malformed JSON or an
unknown major version gives the same kind of one-line `InputError`.  Every writer
goes through `atomic_write` / `atomic_dir`, so a failure never leaves a partial
output behind (CONTRACTS §1).
"""
import contextlib
import json
import math
import numbers
import os
import shutil
import tempfile
from pathlib import Path

from host.errors import InputError


def read_text(path, encoding="utf-8", what="a file"):
    """A file's text, or one InputError saying why it cannot be read."""
    path = Path(path)
    try:
        return path.read_text(encoding=encoding)
    except FileNotFoundError:
        raise InputError(path, None, "no such file") from None
    except IsADirectoryError:
        raise InputError(path, None, f"is a directory, expected {what}") from None
    except UnicodeDecodeError as e:
        raise InputError(path, f"byte {e.start}", f"not {what} ({encoding} text expected)") from None
    except OSError as e:
        raise InputError(path, None, f"cannot read: {e}") from None


def read_json(path):
    text = read_text(path, what="a JSON file")
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise InputError(path, f"line {e.lineno} column {e.colno}", f"malformed JSON: {e.msg}") from None


def split_format(fmt):
    """'kerf.pieces/1' -> ('kerf.pieces', 1); None when it is not of that form."""
    if not isinstance(fmt, str) or "/" not in fmt:
        return None
    family, _, major = fmt.rpartition("/")
    major = major.split(".")[0]
    return (family, int(major)) if major.isdigit() else None


def check_format(doc, path, families, supported_major=1):
    """Check doc['format'] is one of `families` (a name or a tuple of names) at a known major version.

    Returns the family name found."""
    if isinstance(families, str):
        families = (families,)
    if not isinstance(doc, dict):
        raise InputError(path, "top level", "expected a JSON object")
    fmt = doc.get("format")
    parsed = split_format(fmt)
    if parsed is None:
        raise InputError(path, "format", f"missing or malformed format string {fmt!r}; expected one of "
                         + ", ".join(f"{f}/{supported_major}" for f in families))
    family, major = parsed
    if family not in families:
        raise InputError(path, "format", f"is {fmt!r}, expected one of "
                         + ", ".join(f"{f}/{supported_major}" for f in families))
    if major != supported_major:
        raise InputError(path, "format", f"unknown major version {major} of {family} (this kerf reads /{supported_major})")
    return family


def read_format(path, families, supported_major=1):
    doc = read_json(path)
    check_format(doc, path, families, supported_major)
    return doc


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


def check_outputs(outputs, inputs=()):
    """Before a command writes anything: every output can be written where it is asked for (not a folder, its
    folder can be made) and none is one of the inputs (`kerf gcode a.json -o a.json` had replaced its input)."""
    same = {_identity(p): p for p in inputs if p is not None and Path(p).exists()}
    for out in outputs:
        if out is None:
            continue
        out = Path(out)
        if out.is_dir():
            raise InputError(out, None, "is a folder: the output was not written")
        if out.exists() and _identity(out) in same:
            raise InputError(out, None, f"is also an input ({same[_identity(out)]}): not overwritten")
        _writable_folder(out.parent, out)


def _identity(path):
    st = Path(path).stat()
    return st.st_dev, st.st_ino


def _writable_folder(folder, target):
    """Make `folder` (and its parents) or say why it cannot be: one line naming the output, exit 2."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(target, None, f"cannot make its folder {folder}: {e.strerror or e}") from None
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InputError(target, None, f"cannot write into {folder}")


def _tmp_beside(path, suffix=""):
    path = Path(path)
    if path.is_dir():
        raise InputError(path, None, "is a folder: the output was not written")
    _writable_folder(path.parent, path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix + ".tmp", dir=path.parent)
    except OSError as e:
        raise InputError(path, None, f"cannot write it: {e.strerror or e}") from None
    os.fchmod(fd, 0o666 & ~_umask())  # mkstemp makes 0600; an output is an ordinary file
    os.close(fd)
    return Path(tmp)


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path beside `path`; on success it is renamed onto `path`, on error removed."""
    tmp = _tmp_beside(path, Path(path).suffix)
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def atomic_write(path, data):
    """Write text or bytes to `path` all at once."""
    write_files({path: data})


def write_files(files):
    """Write {path: text or bytes} all or nothing: each to a temporary file beside it, and only once every one is
    written are they renamed into place, so a failure part way (a full disk, a fault drawing the last picture)
    leaves none of them.  Compute the data first, then call this."""
    items = list(files.items())
    tmps = []
    try:
        for path, data in items:
            tmps.append(_tmp_beside(path, Path(path).suffix))
            if isinstance(data, (bytes, bytearray)):
                tmps[-1].write_bytes(data)
            else:
                tmps[-1].write_text(data, encoding="utf-8")
        for (path, _), tmp in zip(items, tmps):
            os.replace(tmp, path)
    except BaseException:
        for tmp in tmps:
            tmp.unlink(missing_ok=True)
        raise


def json_text(doc):
    """A kerf JSON document as written to its file."""
    return json.dumps(doc, indent=1) + "\n"


def write_json(path, doc):
    atomic_write(path, json_text(doc))


@contextlib.contextmanager
def atomic_dir(path):
    """Yield a temporary directory; on success its files are moved into `path` (created if needed).

    Files already in `path` that the run did not write are left alone; on error nothing is moved."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InputError(path, None, "is a file, not a folder: nothing was written")
    _writable_folder(path.parent, path)
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", dir=path.parent))
    except OSError as e:
        raise InputError(path, None, f"cannot write beside it: {e.strerror or e}") from None
    os.chmod(tmp, 0o777 & ~_umask())
    try:
        yield tmp
        path.mkdir(parents=True, exist_ok=True)
        items = sorted(tmp.rglob("*"))
        for item in items:  # every destination checked before the first file moves: all or nothing
            dest = path / item.relative_to(tmp)
            if dest.exists() and dest.is_dir() != item.is_dir():
                raise InputError(dest, None, f"is a {'folder' if dest.is_dir() else 'file'} where the run writes a "
                                 f"{'folder' if item.is_dir() else 'file'}: nothing was written")
        for item in items:
            rel = item.relative_to(tmp)
            dest = path / rel
            if item.is_dir():
                dest.mkdir(parents=True, exist_ok=True)
            else:
                dest.parent.mkdir(parents=True, exist_ok=True)
                os.replace(item, dest)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def as_finite(value):
    """A JSON number as a finite float; None for booleans, strings, NaN, inf and integers too large for a float.

    Why not float(value): it takes strings ("0.0", "nan") and booleans (false is 0), and an integer too large
    for a float (10**400 written out in full) raises OverflowError, which readers guarding for ValueError miss."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return None
    try:
        number = float(value)
    except OverflowError:
        return None
    return number if math.isfinite(number) else None


def finite_number(value, path, place):
    """A number of a JSON document as a finite float, or one InputError naming the file and the place."""
    number = as_finite(value)
    if number is None:
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise InputError(path, place, f"expected a number, got {shown(value)}")
        raise InputError(path, place, "expected a finite number")
    return number


def shown(value, chars=40):
    """A bad value as a message quotes it: its repr, at most `chars` long."""
    text = repr(value)
    return text if len(text) <= chars else text[:chars - 1] + "…"
