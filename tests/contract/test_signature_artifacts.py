"""The Signature travels with every form of a kernel: the compiled Kernel, the standalone
module (SIGNATURE_JSON) and the export artifact's header carry the same one, source hash
included; a loaded export and a module are KernelLike and give the digging runtime the
same effects, tries and give-up as the compiled kernel."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

import digfuzz
from digfuzz import rulesets
from digfuzz.compiler.export import write_export
from digfuzz.runtime.kernels import load_export
from digfuzz.compiler.module import write_module
from digfuzz.contract import KernelLike, load_profile
from digfuzz.runtime.controller import Obs
from digfuzz.runtime.kernel_io import KernelIo
from digfuzz.runtime.kernels import load_module

PATH = rulesets.path("arm_digging")


@pytest.fixture(scope="module")
def forms(tmp_path_factory):
    out = tmp_path_factory.mktemp("artifacts")
    text = PATH.read_text(encoding="utf-8")
    ruleset = digfuzz.load(PATH)
    kernel = digfuzz.compile(ruleset)
    sha = hashlib.sha256(text.encode("utf-8")).hexdigest()
    write_module(kernel.ir, out / "k.py", "float32", sha)
    write_export(kernel, out / "k.export", text)
    return kernel, load_module(out / "k.py"), load_export(out / "k.export", text), sha


def test_every_form_carries_the_same_signature(forms):
    kernel, module, exported, sha = forms
    assert kernel.signature.source_sha256 == sha  # the loader hashed the file
    assert module.signature == kernel.signature == exported.signature
    assert kernel.signature.machine == "lab" and kernel.signature.role("give_up").target == "return_to_start"
    for k in (kernel, module, exported):
        assert isinstance(k, KernelLike)


def _obs(rng, n):
    p = rng.uniform(0.0, 20e6, (n, 3))
    return Obs(t=np.zeros(n), p_head=p, p_rod=np.zeros((n, 3)),
               theta=rng.uniform([0, -0.5, 0.3, -0.5], [0, 0.7, 2.8, 2.7], (n, 4)),
               theta_dot=np.zeros((n, 4)), tip_rz=np.zeros((n, 2)), sonar_range=np.full(n, 4.0),
               sonar_valid=np.zeros(n, bool), fill=np.zeros(n))


def test_a_module_and_an_export_dig_like_the_compiled_kernel(forms):
    """Ten ticks of the runtime's kernel call through each form, on the same sensor rows:
    the same effects (to float32 rounding of the universe: 1e-5 of a 3 cm gain), tries and
    give-up."""
    kernel, module, exported, _ = forms
    lab = load_profile("lab")
    ios = [KernelIo.build(k, lab) for k in (kernel, module, exported)]
    assert ios[0].fast and not ios[1].fast and not ios[2].fast
    states = [io.init_state(6) for io in ios]
    rng = np.random.default_rng(7)
    for _ in range(10):
        obs, dp = _obs(rng, 6), rng.uniform(-5e6, 5e6, (6, 3))
        results = []
        for i, io in enumerate(ios):
            states[i], eff, tries, give_up, _ = io.run(states[i], obs, dp)
            results.append((eff, tries, give_up))
        for eff, tries, give_up in results[1:]:
            np.testing.assert_allclose(eff, results[0][0], atol=1e-5 * 0.03)
            np.testing.assert_array_equal(tries, results[0][1])
            np.testing.assert_array_equal(give_up, results[0][2])
