"""The status bits of one output in one row (docs/semantics.md §8): one definition for the
kernel, the reference interpreter and the standalone module (a core file: no imports)."""

import enum


class Status(enum.IntFlag):
    NO_RULE_FIRED = 1  # the output took its no-rule-fired value (§7)
    SENSOR_FAULT = 2  # the row had a non-finite input: every output is faulted (§1.1)
    CLAMPED = 4  # an input was clamped onto its universe this tick (§1.2)


# As plain ints, for jnp.where and for the per-output status arrays.
NO_RULE_FIRED, SENSOR_FAULT, CLAMPED = (int(bit) for bit in Status)
