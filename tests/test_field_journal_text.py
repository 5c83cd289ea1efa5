"""A robot encodes each period's entry once: the journal's line is its JSON
(``journal_text``), and the payload it publishes for recorders (``log_payload``) is built
from that text, byte for byte the payload ``mascot.runtime.wire.encode`` gives the object
``{"head": ..., "line": entry}``; the line the journal writes reads back as the entry. A
payload's seal is HMAC-SHA256 of its key and bytes, judged against the stdlib's HMAC
computed here."""

from __future__ import annotations

import hashlib
import hmac
import json

from hypothesis import given, settings
from hypothesis import strategies as st

from mascot.field.journal import FieldJournal, journal_text, log_payload
from mascot.runtime import auth
from mascot.runtime.wire import encode

json_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(2**53), 2**53)
    | st.floats(allow_nan=False, allow_infinity=False)
    | st.text(max_size=8),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=4)
    ),
    max_leaves=20,
)
entries = st.dictionaries(st.text(max_size=6), json_values, max_size=6)

HEAD = {"run": "r1", "agent": "3", "field": 1, "dt": 0.01, "max_age": 0.03, "pace": 1.0}


@settings(max_examples=200, deadline=None)
@given(head=entries, entry=entries)
def test_the_published_payload_is_the_encoding_of_head_and_line(head, entry):
    assert log_payload(head, journal_text(entry)) == encode({"head": head, "line": entry})


def test_a_period_entry_as_a_robot_writes_it(tmp_path):
    entry = {
        "k": 7,
        "obs": {"t": 0.07, "position": [1.25, -3.5e-12], "neighbors": {}, "inbox": []},
        "pose": {"t": 0.0711, "body": [1.25, -3.5e-12], "point": [1.25, -3.5e-12], "theta": None},
        "mode": "nav",
        "goal": 'R4 \u00e9"quoted"',
        "u": [-0.7, 0.7],
        "events": [],
        "sent": [],
        "ages": {"2": 0.004},
    }
    assert log_payload(HEAD, journal_text(entry)) == encode({"head": HEAD, "line": entry})
    j = FieldJournal(tmp_path / "robot-3.jsonl", "3")
    j.open(HEAD, keep=False)
    j.append_text(journal_text(entry))
    j.close()
    lines = (tmp_path / "robot-3.jsonl").read_text(encoding="utf-8").splitlines()
    assert [json.loads(x) for x in lines] == [HEAD, entry]


@settings(max_examples=100, deadline=None)
@given(secret=st.binary(min_size=16, max_size=64), key=st.text(max_size=40), payload=st.binary())
def test_the_mac_is_hmac_sha256_of_key_and_payload(secret, key, payload):
    want = hmac.new(secret, key.encode() + b"\n" + payload, hashlib.sha256).hexdigest().encode()
    assert auth._mac(secret, key, payload) == want
