"""Orders computed on integer ranks (branch speed4) equal the orders of the natural id keys they replace."""

from hypothesis import given, settings
from hypothesis import strategies as st

from relscene.relations.scene import id_key
from relscene.solvers.supp import Decision, _by_ids

# ids whose natural keys tie ("1", "01", "001" all give ((0, 1, ""),)), mix digits and letters, and repeat
IDS = st.sampled_from(["1", "01", "001", "2", "10", "9", "a", "a1", "a01", "a10", "b", "box2", "box10", "ground", "wall-left"])


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(IDS, IDS), max_size=60))
def test_decisions_by_ids_equal_the_id_key_sort(pairs):
    # detail numbers each decision: equal (supporter, target) keys must keep their input order (a stable sort)
    decisions = [Decision(z, x, None, "paper", "unknown", str(k)) for k, (z, x) in enumerate(pairs)]
    expected = sorted(decisions, key=lambda d: (id_key(d.supporter), id_key(d.target)))  # the sort _by_ids replaced
    assert [d.detail for d in _by_ids(decisions)] == [d.detail for d in expected]


def test_decisions_by_ids_by_hand():
    # natural order: "2" < "10" < "a"; "01" ties with "1" as a supporter, so their targets order them ("2" < "a")
    d = [
        Decision(z, x, None, "paper", "unknown", "") for z, x in [("a", "2"), ("10", "2"), ("2", "10"), ("1", "a"), ("01", "2"), ("2", "2")]
    ]
    got = [(e.supporter, e.target) for e in _by_ids(d)]
    assert got == [("01", "2"), ("1", "a"), ("2", "2"), ("2", "10"), ("10", "2"), ("a", "2")]
