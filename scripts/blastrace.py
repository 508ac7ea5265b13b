"""Which lines of hopsim call BLAS or LAPACK: run a command with every double-precision entry point of
numpy's and scipy's OpenBLAS wrapped, and list the calling hopsim lines (issue 28's bisection tool).

    python scripts/blastrace.py [--out FILE] -- hopsim run valley-plateau --seed 1004 --set max_hops=3 --no-artifacts

A small shared library (built here with gcc) is preloaded: each wrapper saves the argument registers,
asks Python for the innermost hopsim frame of the calling thread, and jumps to the real function, so
it works for any signature. Linux x86-64 only; needs gcc and Python's headers. Libraries that link
OpenBLAS statically (pycolmap) are not seen; switch their kernel with OPENBLAS_CORETYPE instead.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

_NUMPY_SYMBOLS = (  # numpy: CBLAS and LAPACK of libscipy_openblas64_ (ILP64, suffix 64_)
    "scipy_cblas_dgemm64_ scipy_cblas_dgemv64_ scipy_cblas_ddot64_ scipy_cblas_dsyrk64_ scipy_cblas_daxpy64_ "
    "scipy_dgeev_64_ scipy_dgelsd_64_ scipy_dgeqrf_64_ scipy_dgesdd_64_ scipy_dgesv_64_ scipy_dgetrf_64_ "
    "scipy_dorgqr_64_ scipy_dpotrf_64_ scipy_dsyevd_64_")
_SCIPY_SYMBOLS = (  # scipy: Fortran BLAS/LAPACK of libscipy_openblas
    "scipy_dgemm_ scipy_dgemv_ scipy_ddot_ scipy_dgesdd_ scipy_dgesvd_ scipy_dgelsd_ scipy_dgelsy_ scipy_dgeqrf_ "
    "scipy_dgeqp3_ scipy_dsyevr_ scipy_dsyevd_ scipy_dsyev_ scipy_dgetrf_ scipy_dgetrs_ scipy_dpotrf_ "
    "scipy_dpotrs_ scipy_dtrsm_ scipy_dtrsv_ scipy_dgesv_ scipy_dtrtrs_ scipy_dormqr_ scipy_dsyrk_ scipy_dgeev_")
SYMBOLS = [*_NUMPY_SYMBOLS.split(), *_SCIPY_SYMBOLS.split()]

_PRELUDE = r"""#define _GNU_SOURCE
#include <Python.h>
#include <dlfcn.h>
#include <link.h>
#include <stdio.h>
#include <string.h>
static PyObject* mod = NULL; static int busy = 0; static const char* want; static void* found;
static int cb(struct dl_phdr_info* info, size_t size, void* data) { (void)size; (void)data;
  if (found || !info->dlpi_name || !strstr(info->dlpi_name, "openblas")) return 0;
  void* h = dlopen(info->dlpi_name, RTLD_NOW | RTLD_NOLOAD); if (h) { void* p = dlsym(h, want); if (p) found = p; }
  return 0; }
static __attribute__((used)) void* resolve(const char* n) { void* p = dlsym(RTLD_NEXT, n); if (p) return p;
  want = n; found = NULL; dl_iterate_phdr(cb, NULL);
  if (!found) { fprintf(stderr, "blastrace: no %s\n", n); abort(); } return found; }
static __attribute__((used)) void bt_log(long id) { if (busy || !Py_IsInitialized()) return; busy = 1;
  PyGILState_STATE s = PyGILState_Ensure();
  if (!mod) mod = PyImport_ImportModule("blastrace_hits");
  if (mod) { PyObject* r = PyObject_CallMethod(mod, "hit", "l", id); Py_XDECREF(r); }
  if (PyErr_Occurred()) PyErr_Clear();
  PyGILState_Release(s); busy = 0; }
"""
# Saves rdi..r9, rax and xmm0-7 (the SysV argument registers; 7 pushes + 128 bytes keep rsp 16-aligned).
_WRAPPER = r"""static __attribute__((used)) void* real_{i} = 0;
static __attribute__((used)) const char name_{i}[] = "{s}";
__attribute__((naked)) void {s}(void) {{ __asm__ volatile(
 "push %rdi\n push %rsi\n push %rdx\n push %rcx\n push %r8\n push %r9\n push %rax\n sub $128, %rsp\n"
 "movdqu %xmm0,0(%rsp)\n movdqu %xmm1,16(%rsp)\n movdqu %xmm2,32(%rsp)\n movdqu %xmm3,48(%rsp)\n"
 "movdqu %xmm4,64(%rsp)\n movdqu %xmm5,80(%rsp)\n movdqu %xmm6,96(%rsp)\n movdqu %xmm7,112(%rsp)\n"
 "mov ${i}, %rdi\n call bt_log\n"
 "cmpq $0, real_{i}(%rip)\n jne 1f\n lea name_{i}(%rip), %rdi\n call resolve\n mov %rax, real_{i}(%rip)\n 1:\n"
 "movdqu 0(%rsp),%xmm0\n movdqu 16(%rsp),%xmm1\n movdqu 32(%rsp),%xmm2\n movdqu 48(%rsp),%xmm3\n"
 "movdqu 64(%rsp),%xmm4\n movdqu 80(%rsp),%xmm5\n movdqu 96(%rsp),%xmm6\n movdqu 112(%rsp),%xmm7\n"
 "add $128, %rsp\n pop %rax\n pop %r9\n pop %r8\n pop %rcx\n pop %rdx\n pop %rsi\n pop %rdi\n"
 "jmp *real_{i}(%rip)\n"); }}
"""
_HITS = '''import atexit, os, sys
NAMES = {names!r}
hits = {{}}
def hit(i):
    f, stack = sys._getframe(1), []
    while f is not None and len(stack) < 2:
        if "/hopsim/" in f.f_code.co_filename and "/site-packages/" not in f.f_code.co_filename:
            stack.append(f"{{f.f_code.co_filename.split('/hopsim/', 1)[1]}}:{{f.f_lineno}}")
        f = f.f_back
    key = (NAMES[i], *(stack + ["?", ""])[:2])
    hits[key] = hits.get(key, 0) + 1
@atexit.register
def _dump():
    with open(os.environ["BLASTRACE_OUT"] + f".{{os.getpid()}}", "w") as fh:
        for (n, a, b), c in sorted(hits.items(), key=lambda kv: kv[0][1]):
            fh.write(f"{{c:8d}} {{n:24s}} {{a:40s}} <- {{b}}\\n")
'''


def build(tmp: Path) -> Path:
    src = _PRELUDE + "".join(_WRAPPER.format(i=i, s=s) for i, s in enumerate(SYMBOLS))
    (tmp / "shim.c").write_text(src)
    (tmp / "blastrace_hits.py").write_text(_HITS.format(names=SYMBOLS))
    lib = tmp / "shim.so"
    subprocess.run(["gcc", "-O1", "-shared", "-fPIC", f"-I{sysconfig.get_paths()['include']}", str(tmp / "shim.c"),
                    "-o", str(lib), "-ldl"], check=True)
    return lib


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=None, help="write the call sites here (default: print them)")
    ap.add_argument("command", nargs=argparse.REMAINDER, help="the command to trace, after --")
    args = ap.parse_args()
    command = args.command[1:] if args.command[:1] == ["--"] else args.command
    if not command:
        ap.error("give the command to trace after --")
    with tempfile.TemporaryDirectory() as tmp:
        lib = build(Path(tmp))
        env = dict(os.environ, LD_PRELOAD=str(lib), BLASTRACE_OUT=f"{tmp}/hits",
                   PYTHONPATH=os.pathsep.join(p for p in (tmp, os.environ.get("PYTHONPATH")) if p))
        rc = subprocess.run(command, env=env).returncode
        lines = sorted({line for f in Path(tmp).glob("hits.*") for line in f.read_text().splitlines()},
                       key=lambda line: line.split()[2])
    text = "\n".join(lines) + "\n"
    if args.out:
        args.out.write_text(text)
    else:
        sys.stdout.write(text)
    return rc


if __name__ == "__main__":
    raise SystemExit(main())
