"""The runtime's per-tick path as it was before the fast controller tick (commit 1861b9f),
frozen: controller, digging, kernel_io, arm, workcycle, safety, cycle and loop, verbatim but
for their imports (the unchanged modules: digfuzz.sim, digfuzz.runtime.transport).

tests/runtime/test_fast_tick.py holds the new path to the same bits against it, and
benchmarks/bench_loop.py times it beside the new one ("today's path"). Nothing else may
import it; delete it with those two once the comparison is no longer wanted.
"""
