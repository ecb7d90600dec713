"""The code tables of rehab_contracts equal the rehab_msgs constants."""
from __future__ import annotations

import pytest

from rehab_contracts.codes import InteractionMode, Method, PstilLevel, SafetyState

CASES = [
    ("Reference", "METHOD_", Method),
    ("SafetyStatus", "STATE_", SafetyState),
    ("PstilState", "LEVEL_", PstilLevel),
    ("InteractionState", "MODE_", InteractionMode),
]


@pytest.mark.parametrize("msg, prefix, enum", CASES, ids=[c[0] for c in CASES])
def test_codes_match_message_constants(msg, prefix, enum):
    import rehab_msgs.msg as m

    cls = getattr(m, msg)
    consts = {name[len(prefix):]: getattr(cls, name) for name in dir(cls)
              if name.startswith(prefix) and name[len(prefix):].isupper()}
    assert consts, f"{msg} has no {prefix}* constants"
    assert consts == {e.name: int(e) for e in enum}
