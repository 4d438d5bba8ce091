"""A cycle counter readable inside compiled kernels, for ``bitrock dem bench --profile``.

`ticks()` is LLVM's ``readcyclecounter`` (``rdtsc`` on x86-64: a constant-rate
counter on every x86-64 CPU of the last fifteen years, cheap enough to read a few
times per step). The profile converts ticks to seconds by the counter's rate measured
against ``time.perf_counter`` over the same run. On other architectures the
instruction may be privileged, so the kernels read it only when a profile was
asked for, and `profiling_supported` says whether that is possible here.
"""
import platform

from llvmlite import ir
from numba import types
from numba.extending import intrinsic

__all__ = ["ticks", "profiling_supported"]


@intrinsic
def ticks(typingctx):
    """Current value of the CPU's cycle counter (int64). [ticks]"""
    sig = types.int64()

    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(ir.IntType(64), [])
        fn = builder.module.declare_intrinsic("llvm.readcyclecounter", fnty=fnty)
        return builder.call(fn, [])
    return sig, codegen


def profiling_supported() -> bool:
    """Whether `ticks` is an unprivileged constant-rate counter here (x86-64). [-]"""
    return platform.machine().lower() in ("x86_64", "amd64")
