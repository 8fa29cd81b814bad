"""argparse types for the command line's numbers: a bad value is a usage error (exit 2) naming the flag."""
import argparse
import math


def _integer(text, lowest, what):
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if v < lowest:
        raise argparse.ArgumentTypeError(f"expected a {what} integer, got {v}")
    return v


def positive_int(text):
    return _integer(text, 1, "positive")


def nonneg_int(text):
    return _integer(text, 0, "non-negative")


def _finite(text):
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text}")
    return v


def nonneg_float(text):
    v = _finite(text)
    if v < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative number, got {text}")
    return v


def positive_float(text):
    v = _finite(text)
    if v <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text}")
    return v


def sim_speed(text):
    """The simulated cell's speed: 'max' or a positive factor of real time (kept as text: the sim port reads it)."""
    if text != "max":
        try:
            v = float(text)
        except ValueError:
            v = math.nan
        if not (math.isfinite(v) and v > 0):
            raise argparse.ArgumentTypeError(f"expected a positive number or 'max', got {text!r}")
    return text


def at_most(kind, highest):
    """`kind` (one of the types above) of at most `highest`, where more runs out of memory or range:
    --refine-factor 1000 ended in a segmentation fault inside nlopt, a lattice cell of 1e308 mm in infinite
    coordinates."""
    def read(text):
        v = kind(text)
        if v > highest:
            raise argparse.ArgumentTypeError(f"expected at most {highest:g}, got {text}")
        return v
    return read


cell_size_mm = at_most(positive_float, 1000.0)  # a lattice cell's side: a metre is already no puzzle
