"""The constants the core files must carry themselves (the standalone module copies them
without their imports) stay equal to the language's one definition."""

from digfuzz.compiler import kernel_core, module, reference, status
from digfuzz.dsl import vocabulary


def test_the_counter_reset_threshold_is_the_languages():
    assert kernel_core.RESET_THRESHOLD == vocabulary.RESET_THRESHOLD


def test_status_bits_are_defined_once_and_shipped_with_the_standalone_module():
    assert (kernel_core.NO_RULE_FIRED, kernel_core.SENSOR_FAULT, kernel_core.CLAMPED) == \
        (reference.NO_RULE_FIRED, reference.SENSOR_FAULT, reference.CLAMPED) == (1, 2, 4)
    assert "status.py" in module.CORE_FILES
    assert status.Status(3) == status.Status.NO_RULE_FIRED | status.Status.SENSOR_FAULT
