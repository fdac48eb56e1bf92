"""Self-check of a twin's C code: compiled warning-free by gcc, no symbol outside the model's
prefix, and every function equal to its CasADi original at random points."""

import ctypes
import os
import shutil
import subprocess
import tempfile

import numpy as np

import sampling

CFLAGS = ["-O1", "-std=c99"]
# Largest relative difference |C - CasADi| / (1 + |CasADi|).
TOL = 1e-12
POINTS = 4


class CFunction:
    """One generated C function called through ctypes."""

    def __init__(self, lib, name):
        self.f = getattr(lib, name)
        self.f.restype = ctypes.c_int
        wk = getattr(lib, name + "_work")
        wk.restype = ctypes.c_int
        sz = [ctypes.c_longlong() for _ in range(4)]
        wk(*[ctypes.byref(s) for s in sz])
        self.sz = [s.value for s in sz]
        spo = getattr(lib, name + "_sparsity_out")
        spo.restype = ctypes.POINTER(ctypes.c_longlong)
        sp = spo(0)
        self.rows, self.cols = sp[0], sp[1]
        if sp[2] == 1:  # compact dense: [nrow, ncol, 1]
            self.nnz, self.pattern = self.rows * self.cols, None
        else:  # CCS: [nrow, ncol, colind (ncol + 1), row (nnz)]
            colind = [sp[2 + j] for j in range(self.cols + 1)]
            self.nnz = colind[-1]
            rows = [sp[3 + self.cols + t] for t in range(self.nnz)]
            self.pattern = [(rows[t], j) for j in range(self.cols)
                            for t in range(colind[j], colind[j + 1])]

    def __call__(self, *inputs):
        arrs = [np.ascontiguousarray(np.atleast_1d(a), dtype=np.float64) for a in inputs]
        arg = (ctypes.POINTER(ctypes.c_double) * max(self.sz[0], len(arrs), 1))()
        for i, a in enumerate(arrs):
            arg[i] = a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        out = np.zeros(max(self.nnz, 1))
        res = (ctypes.POINTER(ctypes.c_double) * max(self.sz[1], 1))()
        res[0] = out.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        iw = (ctypes.c_longlong * max(self.sz[2], 1))()
        w = (ctypes.c_double * max(self.sz[3], 1))()
        rc = self.f(arg, res, iw, w, 0)
        if rc != 0:
            raise RuntimeError(f"C function returned {rc}")
        if self.pattern is None:
            return out[:self.nnz].reshape((self.rows, self.cols), order="F")
        dense = np.zeros((self.rows, self.cols))
        for t, (r, c) in enumerate(self.pattern):
            dense[r, c] = out[t]
        return dense


def compile_shared(out, name, tmp):
    """Compiles `<name>.c` with -Wall; returns the shared object and the warning count, after
    checking that every exported symbol starts with the model's name."""
    src = os.path.join(out, name + ".c")
    obj = os.path.join(tmp, name + ".o")
    r = subprocess.run(["gcc", "-c", *CFLAGS, "-Wall", "-fPIC", src, "-o", obj],
                       capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"gcc failed on {src}:\n{r.stderr}")
    syms = subprocess.run(["nm", "-g", "--defined-only", obj], capture_output=True, text=True,
                          check=True).stdout.split("\n")
    stray = [s.split()[-1] for s in syms if s.strip() and not s.split()[-1].startswith(name)]
    if stray:
        raise RuntimeError(f"{src} exports symbols outside its prefix {name}: {stray}")
    so = os.path.join(tmp, name + ".so")
    subprocess.run(["gcc", "-shared", obj, "-o", so, "-lm"], check=True)
    return so, r.stderr.count("warning:")


def inputs_for(F, sampler, ranges, rng):
    """Random inputs of Function `F`: stage arguments within `ranges` (the sampler's check
    ranges), or an NLP point."""
    names = [F.name_in(i) for i in range(F.n_in())]
    if names[:2] == ["z", "P"]:
        L = sampler.L
        inst = sampler.sample(sampler.plan()[0])
        P = sampler.nlp.pack(inst["x_init"], inst["p"], inst["s"], inst["obstacles"])
        ins = [rng.uniform(-1.5, 1.5, L.n), np.array(P)]
        if len(names) == 4:
            ins += [np.array([rng.uniform(0.5, 2.0)]), rng.uniform(-1.0, 1.0, F.numel_in(3))]
        return ins
    nout = F.numel_in(5) if F.n_in() == 6 else None
    return sampling.stage_point(rng, ranges, nout)


def check(out, name, fns, sampler):
    """Returns (warnings, worst relative error, evaluations); raises on a mismatch."""
    tmp = tempfile.mkdtemp(prefix="codegen_check_")
    try:
        so, warnings = compile_shared(out, name, tmp)
        lib = ctypes.CDLL(so)
        rng = np.random.default_rng(7)
        ranges = sampler.check_ranges()
        worst, count = 0.0, 0
        for F in fns:
            cf = CFunction(lib, F.name())
            if (cf.rows, cf.cols) != F.size_out(0):
                raise RuntimeError(f"{F.name()}: C shape {(cf.rows, cf.cols)}")
            for _ in range(POINTS):
                ins = inputs_for(F, sampler, ranges, rng)
                ref = np.array(F(*ins).full())
                got = cf(*ins)
                err = float(np.max(np.abs(ref - got) / (1 + np.abs(ref)))) if ref.size else 0.0
                if not err <= TOL:
                    raise RuntimeError(f"C/CasADi mismatch in {F.name()}: {err}")
                worst, count = max(worst, err), count + 1
        return warnings, worst, count
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
