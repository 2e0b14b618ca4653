"""The one place where every athena command writes its output folder (``--out``).

``athena simulate``, ``athena steady`` and ``athena replay`` (and ``athena bag
repair``) all write through :func:`output_folder`:

>>> with output_folder("runs/pickup") as staging:
...     write_everything(staging)          # CSV, summary, bag, plots: all into `staging`
... # only here, with everything written, does runs/pickup appear (or change)

The rules, and why:

* **Checked first.** Before any work, the target is checked: not a file, not
  below a file, not a symbolic link, and writable (a staging folder is
  created there at once, so a read-only file system, ``/proc``, a missing
  permission or a full directory fails in the first second, not after the
  run).  Every refusal is an :class:`~athena_ros.errors.InputError`: one line,
  exit 2.
* **Staged beside the target.** Everything is written into a fresh hidden
  folder ``.NAME.tmp-XXXXXXXX`` in the target's parent: the same file system,
  so moving it into place is a ``rename``, not a copy.
* **Moved into place only when complete.**  When the ``with`` block ends
  normally the files are flushed to disk (``fsync``) and the staging folder is
  renamed to the target.  If the block raises (bad input, a diverging run, a
  full disk, Ctrl-C), the staging folder is removed and the target is left
  exactly as it was: a failed run never leaves an output that looks complete.
  An ``OSError`` while writing (``ENOSPC``, ``EFBIG``, ``EROFS``, ``EACCES``…)
  becomes one line naming the file and the reason, exit 2.
* **An existing output is replaced whole, never merged.**  If the target
  exists it is renamed aside (``.NAME.old-XXXXXXXX``), the staging folder is
  renamed to the target, and the old one is then deleted.  New files are
  therefore never mixed with an older run's (a run with ``--no-plots`` after
  one with plots leaves no stale plots).  Between the two renames the target
  is briefly absent, never half-written.  Only a folder that is empty, or
  that athena wrote (it holds :data:`MARKER`, or only names athena writes:
  :data:`KNOWN_NAMES`), is replaced; a folder with anything else in it (say
  ``--out .`` or ``--out ~``) is refused, so that athena never deletes a
  user's files.
* **Symbolic links are not followed.**  An ``--out`` that is itself a link
  is refused (writing through it would put the run somewhere else and
  replacing it would destroy the link).  Links inside an old output that is
  being replaced are removed as links; what they point to is never touched
  (:func:`shutil.rmtree` does not follow them).
* **A process killed mid-run** (SIGKILL, power loss) can leave a
  ``.NAME.tmp-*`` (or, killed between the two renames, a ``.NAME.old-*``)
  folder beside the target: hidden, and named as incomplete.  Nothing with
  the target's name is ever incomplete.  Such leftovers may be deleted by
  hand; athena does not delete them itself (another run may own them).
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import shutil
import tempfile
import time
from collections.abc import Iterable, Iterator
from pathlib import Path

from athena_ros.errors import InputError

#: The file athena writes into every output folder it completes (command, time, files).
MARKER = ".athena-output.json"

#: Every name athena has written into an output folder (for folders from before :data:`MARKER`).
KNOWN_NAMES = frozenset(
    {
        MARKER,
        # athena simulate
        "timeseries.csv", "summary.json", "run", "tension.png", "torque.png", "well_path.png",
        # athena steady
        "steady.csv", "broomstick.csv", "steady_summary.json", "steady.png", "broomstick.png",
        # athena replay
        "replay", "predictions.csv", "hookload_comparison.csv", "torque_comparison.csv", "replay.png",
    }
)


def _fail(option: str, target: Path, text: str) -> InputError:
    return InputError(f"{option} {target}: {text}")


def _first_existing_ancestor(path: Path) -> Path:
    for parent in path.parents:
        if os.path.lexists(parent):
            return parent
    return Path(".")


def absolute(target: str | os.PathLike[str], option: str = "--out") -> Path:
    """``target`` made absolute lexically (``.`` and ``..`` folded, links not resolved)."""
    text = os.fspath(target)
    if not text or "\0" in str(text):
        raise InputError(f"{option} {text!r}: is not a usable path")
    out = Path(os.path.abspath(text))
    if not out.name:
        raise _fail(option, Path(text), "is the root folder; choose a folder to write into")
    return out


def check_target(target: Path, option: str = "--out") -> None:
    """Refuse a target that is a file, below a file, a symbolic link, or an unreplaceable folder."""
    target = absolute(target, option)
    if target.is_symlink():
        raise _fail(option, target, f"is a symbolic link (to {os.readlink(target)}); athena does not write "
                    "through links: give the real folder")
    if os.path.lexists(target) and not target.is_dir():
        raise _fail(option, target, "is a file, not a folder; choose a folder name")
    if not os.path.lexists(target):
        ancestor = _first_existing_ancestor(target)
        if not ancestor.is_dir():
            raise _fail(option, target, f"{ancestor} is a file, not a folder")
    else:
        check_replaceable(target, option)


def check_replaceable(target: Path, option: str = "--out") -> None:
    """An existing folder may be replaced if it is empty or holds only what athena writes."""
    try:
        names = sorted(os.listdir(target))
    except OSError as err:
        raise _fail(option, target, f"cannot be read ({err.strerror})") from err
    if not names or MARKER in names:
        return
    foreign = [name for name in names if name not in KNOWN_NAMES]
    if foreign:
        shown = ", ".join(foreign[:3]) + (", …" if len(foreign) > 3 else "")
        raise _fail(option, target, f"exists and holds files athena did not write ({shown}); athena replaces an "
                    "output folder whole, so choose a new or empty folder")


@contextlib.contextmanager
def writing(path: Path) -> Iterator[None]:
    """Name ``path`` in an ``OSError`` raised while it is written (ENOSPC and EFBIG come without a name)."""
    try:
        yield
    except OSError as err:
        if not err.filename:
            err.filename = str(path)
        raise


def _describe(err: OSError, staging: Path, target: Path) -> str:
    """``cannot write FILE: REASON`` (the file as it will be named in the target, where known: :func:`writing`)."""
    where = ""
    if err.filename:
        name = Path(os.fsdecode(err.filename))
        with contextlib.suppress(ValueError):
            name = target / name.relative_to(staging)
        where = f" {name}"
    reason = err.strerror or str(err) or type(err).__name__
    return f"cannot write{where or ' the output'}: {reason}"


def _fsync_tree(root: Path) -> None:
    """Flush every regular file below ``root`` and the folders themselves to disk (links not followed)."""
    for folder, _, files in os.walk(root, followlinks=False):
        for name in files:
            path = os.path.join(folder, name)
            if os.path.islink(path):
                continue
            fd = os.open(path, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
        _fsync_dir(Path(folder))


def _fsync_dir(folder: Path) -> None:
    with contextlib.suppress(OSError):  # not every file system can fsync a directory
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _write_marker(staging: Path, command: str) -> None:
    files = sorted(str(p.relative_to(staging)) for p in staging.rglob("*") if p.is_file() and p.name != MARKER)
    content = {"command": command, "completed_unix_s": time.time(), "files": files}
    (staging / MARKER).write_text(json.dumps(content, indent=2) + "\n", encoding="utf-8")


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _remove(path: Path) -> None:
    """Remove a folder tree without following links, ignoring what cannot be removed."""
    shutil.rmtree(path, ignore_errors=True)


def _commit(staging: Path, target: Path, option: str) -> None:
    parent = target.parent
    if not os.path.lexists(target):
        try:
            os.rename(staging, target)
        except OSError as err:
            if err.errno not in (errno.EEXIST, errno.ENOTEMPTY):
                raise
            # created by someone else while we ran: replace it like an old output
        else:
            _fsync_dir(parent)
            return
    check_target(target, option)
    aside = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-", dir=parent))
    os.rename(target, aside)  # onto the empty reserved folder: POSIX rename replaces an empty directory
    try:
        os.rename(staging, target)
    except OSError:
        os.rename(aside, target)
        raise
    _fsync_dir(parent)
    _remove(aside)


@contextlib.contextmanager
def staging_beside(target: Path, option: str = "--out") -> Iterator[Path]:
    """A fresh hidden folder ``.NAME.tmp-XXXXXXXX`` beside ``target`` (its parents are created), removed at
    the end whatever happens; an ``OSError`` inside becomes one line naming the file (exit 2).

    The caller moves what it completed out of it (:func:`install`, or :func:`output_folder` does it)."""
    parent = target.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=f".{target.name}.tmp-", dir=parent))
        os.chmod(staging, 0o777 & ~_umask())  # mkdtemp makes 0700; the output gets what mkdir would give
    except OSError as err:
        raise _fail(option, target, f"cannot be created ({err.strerror or err})") from err
    try:
        yield staging
    except OSError as err:
        raise _fail(option, target, _describe(err, staging, target)) from err
    except InputError as err:  # e.g. a BagError naming a file in the staging folder: name it as in the target
        text = str(err)
        if str(staging) not in text:
            raise
        raise type(err)(text.replace(str(staging), str(target))) from err
    finally:
        _remove(staging)


def install(staged: Path, target: Path, *, backup: Path | None = None, option: str = "--out") -> None:
    """Move a completed file or folder into place at ``target`` by rename (same file system).

    With ``backup``, an existing ``target`` is first renamed to ``backup``
    (which must not exist); without, ``target`` must not exist.
    """
    if backup is not None and os.path.lexists(target):
        if os.path.lexists(backup):
            raise _fail(option, target, f"the backup {backup} exists already; move it away first")
        os.rename(target, backup)
        try:
            os.rename(staged, target)
        except OSError:
            os.rename(backup, target)
            raise
    else:
        if os.path.lexists(target):
            raise _fail(option, target, "exists already; choose a new name")
        os.rename(staged, target)
    _fsync_dir(target.parent)


@contextlib.contextmanager
def output_folder(
    target: str | os.PathLike[str], *, option: str = "--out", command: str = "athena"
) -> Iterator[Path]:
    """Check ``target``, yield a staging folder beside it, and move it into place when the block succeeds.

    See the module docstring for the rules.  ``option`` names the argument in
    messages; ``command`` is recorded in :data:`MARKER`.
    """
    out = absolute(target, option)
    check_target(out, option)
    with staging_beside(out, option) as staging:
        yield staging
        _write_marker(staging, command)
        _fsync_tree(staging)
        _commit(staging, out, option)


def leftovers(target: str | os.PathLike[str]) -> list[Path]:
    """Staging or set-aside folders of ``target`` left by killed runs (``.NAME.tmp-*``, ``.NAME.old-*``)."""
    out = Path(target)
    patterns: Iterable[str] = (f".{out.name}.tmp-*", f".{out.name}.old-*")
    return sorted(p for pattern in patterns for p in out.parent.glob(pattern))
