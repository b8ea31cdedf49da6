"""bench/policy_ref.py's PyTorch network has the parameter count of the libtorch policy
(docs/policy.md: 2,096,540; the libtorch side is PolicyModel.DefaultPolicyHasTheDocumentedParameterCount),
so `gazeprompt bench policy` and the reference time the same network size."""

import importlib.util
import os
import pathlib

SOURCE = pathlib.Path(os.environ.get("GP_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))


def load_reference():
    spec = importlib.util.spec_from_file_location("policy_ref", SOURCE / "bench" / "policy_ref.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_reference_policy_has_the_documented_parameter_count():
    ref = load_reference()
    model = ref.Policy()
    assert sum(p.numel() for p in model.parameters()) == 2_096_540
    assert (ref.HEAD, ref.WW, ref.WH, ref.D, ref.HEADS, ref.H, ref.TW) == (224, 128, 96, 64, 4, 10, 64)
    assert (ref.KP, ref.WKP) == (32, 16)
