"""Two interpretations of one formula language: concrete Python values and z3 terms.

The spec (``proofs.spec``) and the table model (``proofs.model``) are written once against ``ops``. Evaluated with
``PY`` they compute a concrete decision fast enough to compare with ``kernel.step`` on every point of the finite
abstract space (the drift check); evaluated with ``Z3`` they are the z3 model that the proofs quantify over, with
symbolic integer times. Both readings are of the same text, so what is enumerated is what is proved.
"""
from __future__ import annotations

import functools

import z3


class PyOps:
    """Concrete evaluation: every operator on Python bools and ints."""

    symbolic = False

    @staticmethod
    def If(c, a, b):
        return a if c else b

    @staticmethod
    def And(*xs):
        return all(xs)

    @staticmethod
    def Or(*xs):
        return any(xs)

    @staticmethod
    def Not(x):
        return not x

    @staticmethod
    def Implies(a, b):
        return (not a) or b

    @staticmethod
    def Max(*xs):
        return max(xs)

    @staticmethod
    def Min(*xs):
        return min(xs)

    @staticmethod
    def Sum(xs):
        return sum(xs)

    @staticmethod
    def Int(v):
        return int(v)

    @staticmethod
    def Bool(v):
        return bool(v)


class Z3Ops:
    """Symbolic evaluation: the same operators building z3 terms."""

    symbolic = True

    @staticmethod
    def If(c, a, b):
        if isinstance(c, bool):
            return a if c else b
        return z3.If(c, a, b)

    @staticmethod
    def And(*xs):
        if any(x is False for x in xs):
            return z3.BoolVal(False)
        rest = [x for x in xs if x is not True]
        return z3.And(*rest) if rest else z3.BoolVal(True)

    @staticmethod
    def Or(*xs):
        if any(x is True for x in xs):
            return z3.BoolVal(True)
        rest = [x for x in xs if x is not False]
        return z3.Or(*rest) if rest else z3.BoolVal(False)

    @staticmethod
    def Not(x):
        if isinstance(x, bool):
            return not x
        return z3.Not(x)

    @staticmethod
    def Implies(a, b):
        return z3.Implies(a, b)

    @staticmethod
    def Max(*xs):
        return functools.reduce(lambda a, b: z3.If(a >= b, a, b), xs)

    @staticmethod
    def Min(*xs):
        return functools.reduce(lambda a, b: z3.If(a <= b, a, b), xs)

    @staticmethod
    def Sum(xs):
        xs = list(xs)
        return z3.Sum(xs) if xs else z3.IntVal(0)

    @staticmethod
    def Int(v):
        return z3.IntVal(int(v))

    @staticmethod
    def Bool(v):
        return z3.BoolVal(bool(v))


PY = PyOps()
Z3 = Z3Ops()
