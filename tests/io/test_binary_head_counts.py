"""The binary-file test counts control bytes as its rule says, whatever the bytes.

``binary_head`` against the rule written out (NUL anywhere, or more than max(2, 1 %) of the
first block control bytes other than tab, line ends, form feed and Ctrl-Z) on generated
blocks: text with a few or many control bytes, random bytes, and the exact threshold.
"""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from isocorrect.io.inputs import binary_head

ALLOWED = (9, 10, 11, 12, 13, 26)


def _rule(head: bytes) -> bool:
    if head.startswith((b"PAR1", b"\xff\xfe", b"\xfe\xff", b"\xef\xbb\xbf")):
        return False
    if b"\x00" in head:
        return True
    ctrl = sum(1 for b in head if b < 32 and b not in ALLOWED)
    return ctrl > max(2, 0.01 * len(head))


@settings(max_examples=300, deadline=None)
@given(text=st.binary(min_size=0, max_size=3000),
       ctrl=st.lists(st.sampled_from([c for c in range(1, 32) if c not in ALLOWED]),
                     max_size=60),
       base=st.sampled_from([b"", b"time_s,torque_nm\n0.01,1.5\n" * 40]))
def test_the_count_is_the_rule(text, ctrl, base):
    head = base + bytes(ctrl) + text
    assert binary_head(head) == _rule(head)


def test_the_threshold_itself():
    # more than max(2, 1 % of the block) control bytes: binary
    assert binary_head(b"a" * 197 + b"\x01\x02\x03")  # 3 of 200 > 2
    assert not binary_head(b"a" * 298 + b"\x01\x02")  # 2 of 300: not above 2
    assert not binary_head(b"a" * 397 + b"\x01\x02\x03")  # 3 of 400: not above 4
    assert binary_head(b"a" * 395 + b"\x01" * 5)  # 5 of 400 > 4
