"""The FMU state codec (fmu_src/fmu_state_codec.py): every value an FMU state holds round-trips
exactly, shared references and cycles included, and bytes it did not write are refused without
calling anything."""

from __future__ import annotations

import collections
import enum
import importlib.util
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pytest

_spec = importlib.util.spec_from_file_location(
    "fmu_state_codec", Path(__file__).resolve().parents[2] / "fmu_src" / "fmu_state_codec.py")
codec = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(codec)
OWN = frozenset((__name__.split(".")[0],))


class Imu(NamedTuple):
    ax: float = 0.0
    yaw_rate: float = 0.0


class Colour(enum.IntEnum):
    RED = 1
    GREEN = 2


@dataclass(frozen=True)
class Gains:
    gain: float = 1.5
    name: str = "front"


class Block:
    __slots__ = ("state", "gains", "parent")

    def __init__(self, gains: Gains) -> None:
        self.state = np.array([[1.0, -0.0], [math.inf, 2.5e-310]])
        self.gains = gains
        self.parent = None


class Holder:
    def __init__(self) -> None:
        self.gains = Gains(2.0)
        self.blocks = [Block(self.gains), Block(self.gains)]
        self.blocks[0].parent = self  # a cycle through an object
        self.history = collections.deque([1.0, 2.0], maxlen=5)
        self.table = {1: "one", (2, 3): frozenset({4}), "nan": math.nan}
        self.colour = Colour.GREEN
        self.count = np.int64(7)
        self.level = np.float64(0.1)
        self.rng = np.random.default_rng(42)
        self.flags = np.array([True, False])


def _round_trip(value):
    return codec.decode_state(codec.encode_state(value, OWN), OWN)


def test_every_kind_of_value_round_trips_exactly():
    original = Holder()
    copy = _round_trip(original)
    assert type(copy) is Holder and copy is not original
    assert copy.gains == original.gains and type(copy.gains) is Gains
    assert copy.blocks[0].gains is copy.blocks[1].gains is copy.gains  # shared stays shared
    assert copy.blocks[0].parent is copy  # the cycle is rebuilt
    assert copy.blocks[1].parent is None
    for a, b in zip(copy.blocks, original.blocks):
        assert a.state.dtype == b.state.dtype and a.state.shape == b.state.shape
        assert a.state.tobytes() == b.state.tobytes()  # -0.0, inf and a subnormal bit for bit
    assert copy.history == original.history and copy.history.maxlen == 5
    assert copy.table[1] == "one" and copy.table[(2, 3)] == frozenset({4}) and math.isnan(copy.table["nan"])
    assert copy.colour is Colour.GREEN
    assert type(copy.count) is np.int64 and copy.count == 7
    assert type(copy.level) is np.float64 and copy.level == original.level
    assert np.array_equal(copy.flags, original.flags) and copy.flags.dtype == bool
    assert np.array_equal(copy.rng.random(5), original.rng.random(5))  # the generator continues alike


def test_sequences_of_plain_values_keep_their_types_and_their_sharing():
    """Sequences of only None, bool, int, float and str are written in one piece: each element must
    come back with its type (1 stays int, True stays bool, -0.0 keeps its sign) and a shared one
    stays shared, beside sequences that hold containers."""
    shared = [1.0, -0.0, float("inf"), 2, True, None, "x"]
    value = [shared, shared, (1.5, 2, False), collections.deque([0.25, 3], maxlen=4), [shared, [1, 2.0]],
             frozenset({1, 2.5}), []]
    copy = _round_trip(value)
    assert copy[0] is copy[1] is copy[4][0] and copy[0] is not shared
    assert [type(v) for v in copy[0]] == [type(v) for v in shared] and math.copysign(1.0, copy[0][1]) == -1.0
    assert copy[2] == (1.5, 2, False) and [type(v) for v in copy[2]] == [float, int, bool]
    assert copy[3] == collections.deque([0.25, 3]) and copy[3].maxlen == 4 and type(copy[3][1]) is int
    assert copy[4][1] == [1, 2.0] and type(copy[4][1][1]) is float
    assert copy[5] == frozenset({1, 2.5}) and copy[6] == []


def test_a_named_tuple_of_this_fmu_round_trips_with_its_class_and_its_sharing():
    imu = Imu(1.5, -math.inf)
    value = _round_trip({"now": imu, "last": imu, "nested": (Imu(), [imu])})
    assert type(value["now"]) is Imu and value["now"] == imu and value["now"].yaw_rate == -math.inf
    assert value["now"] is value["last"] is value["nested"][1][0]
    assert type(value["nested"][0]) is Imu and value["nested"][0] == Imu()


def test_the_payload_is_json_of_numbers_and_names():
    tree = json.loads(codec.encode_state(Holder(), OWN))
    assert tree["$"] == "object" and tree["class"].endswith(":Holder")


@pytest.mark.parametrize("value", [print, Path("x"), np.array([object()]), b"bytes", collections.OrderedDict()])
def test_values_of_no_class_of_this_fmu_cannot_be_stored(value):
    with pytest.raises(codec.StateFormatError):
        codec.encode_state({"x": value}, OWN)


def _node(tag: str, **fields) -> dict:
    return {"$": tag, **fields}


_CLASS = f"{__name__}:Holder"


@pytest.mark.parametrize("tree", [
    _node("object", **{"class": "posix:system", "v": []}),
    _node("object", **{"class": "builtins:eval", "v": []}),
    _node("object", **{"class": "subprocess:Popen", "v": []}),
    _node("object", **{"class": f"{__name__}:_round_trip", "v": []}),  # our function, not a class
    _node("object", **{"class": f"{__name__}:Colour", "v": []}),  # an enum built without its value
    _node("object", **{"class": f"{__name__}:np", "v": []}),  # a module imported into ours
    _node("object", **{"class": f"{__name__}.never_imported:Thing", "v": []}),
    _node("object", **{"class": _CLASS, "v": [["__class__", 1]]}),
    _node("object", **{"class": _CLASS, "v": [["not an identifier", 1]]}),
    _node("enum", **{"class": f"{__name__}:Colour", "v": 3}),
    _node("namedtuple", **{"class": _CLASS, "v": []}),  # not a named tuple
    _node("namedtuple", **{"class": f"{__name__}:Imu", "v": [1.0]}),  # one item of two
    _node("ndarray", dtype="|O", shape=[1], data="00" * 8),
    _node("ndarray", dtype="<f8", shape=[4], data="00" * 8),  # fewer bytes than its shape
    _node("ndarray", dtype="<f8", shape=[-1], data=""),
    _node("ref", id=0),  # a reference to nothing defined
    _node("tuple", v=[_node("ref", id=0)]),  # a tuple containing itself
    _node("pickle", v=[]),
    {"no tag": 1},
    _node("dict", v=[[[1], 2]]),  # an unhashable key
    _node("deque", v=[], maxlen=-1),
])
def test_a_forged_tree_is_refused(tree):
    with pytest.raises(codec.StateFormatError):
        codec.decode_state(json.dumps(tree).encode(), OWN)


def test_a_class_outside_the_own_packages_is_refused_even_when_loaded():
    data = codec.encode_state(Gains(), OWN)
    with pytest.raises(codec.StateFormatError):
        codec.decode_state(data, frozenset(("another_fmu_lib",)))


@pytest.mark.parametrize("data", [b"\x80\x04K\x01.", b"\xff\xfe", b"[" * 100000, b"{}"])
def test_bytes_that_are_not_a_state_are_refused(data):
    with pytest.raises(codec.StateFormatError):
        codec.decode_state(data, OWN)
