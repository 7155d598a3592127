"""Errors that the command line turns into a one-line message and exit code 2, and the checks of
input values that raise them (light: the command line checks its options before importing the
studies)."""
import math


class RailhuntInputError(ValueError):
    """Bad input: a broken file, an unknown parameter, a value outside its physical range.

    The message names the problem (and the file or key) in one line; the CLI prints it as
    ``railhunt: error: <message>`` and exits with code 2.
    """


def positive_values(name: str, values, unit: str) -> list[float]:
    """``values`` as a non-empty list of finite floats > 0, else a one-line input error."""
    out = [float(v) for v in values]
    if not out or any(not (math.isfinite(v) and v > 0) for v in out):
        raise RailhuntInputError(f"{name} must be finite and > 0 [{unit}]")
    return out


def read_toml(path, what: str | None = None) -> dict:
    """The tables of the TOML file ``path``; a missing, unreadable or invalid file is a one-line
    input error naming ``what`` (default: the path) and the problem."""
    import tomllib
    from pathlib import Path

    name = what or str(path)
    try:
        return tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise RailhuntInputError(f"{name}: no such file") from None
    except UnicodeDecodeError:
        raise RailhuntInputError(f"{name}: not a TOML file (not UTF-8 text)") from None
    except OSError as exc:
        raise RailhuntInputError(f"{name}: cannot read ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise RailhuntInputError(f"{name}: not valid TOML ({str(exc).splitlines()[0]})") from None


def interrupted(exc: BaseException) -> bool:
    """Whether ``exc`` is a Ctrl-C: a ``KeyboardInterrupt``, or an exception whose chain of causes
    and contexts holds one.

    A Ctrl-C that arrives inside a numba-compiled call comes out of the call as ``SystemError:
    CPUDispatcher(...) returned a result with an exception set``, the ``KeyboardInterrupt`` only as
    its cause; an ``except Exception`` that records failures would take it for a failed run.
    """
    todo, seen = [exc], set()
    while todo:
        e = todo.pop()
        if e is None or id(e) in seen:
            continue
        if isinstance(e, KeyboardInterrupt):
            return True
        seen.add(id(e))
        todo += [e.__cause__, e.__context__]
    return False


def reraise_interrupt(exc: BaseException) -> None:
    """Raise ``KeyboardInterrupt`` if ``exc`` is a Ctrl-C (:func:`interrupted`); else return.

    Called first in every ``except Exception`` that records a failed run and goes on, so that a
    Ctrl-C stops the command (which says what is saved) instead of being recorded as a failure.
    """
    if interrupted(exc):
        raise KeyboardInterrupt from exc
