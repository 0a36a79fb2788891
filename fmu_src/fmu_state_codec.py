"""A serialised FMU state that holds only numbers and names: encoding it cannot run code.

``fmi2SerializeFMUstate`` hands the host bytes it may keep on disk, send over a network and give
back to ``fmi2DeSerializeFMUstate`` of any instance of the same FMU. Whoever can edit those bytes
must not be able to make the host run anything, so the payload is not a pickle (which calls any
callable it names) but JSON with a few tagged nodes:

==============================  ==================================================================
JSON                            Python value
==============================  ==================================================================
null, true/false, numbers       ``None``, ``bool``, ``int``, ``float`` (``NaN``/``Infinity`` as
                                Python's ``json`` writes them; ``repr`` round-trips every double)
string                          ``str``
array                           ``list``
``{"$": "tuple", "v": [...]}``  ``tuple`` (likewise ``set``, ``frozenset``)
``{"$": "dict", "v": [[k, v]]}``  ``dict`` with keys of any encodable type, in order
``{"$": "deque", ...}``         ``collections.deque`` with its ``maxlen``
``{"$": "ndarray", ...}``       a numeric ``numpy.ndarray``: dtype string, shape, base-16 bytes
``{"$": "npscalar", ...}``      a numeric numpy scalar (``numpy.float64`` …)
``{"$": "rng", ...}``           a ``numpy.random.Generator`` on PCG64, by its bit generator's state
``{"$": "enum", ...}``          a member of one of this FMU's ``Enum`` classes, by value
``{"$": "namedtuple", ...}``    an instance of one of this FMU's ``NamedTuple`` classes: its items
``{"$": "object", ...}``        an instance of one of this FMU's classes: class name and attributes
``{"$": "ref", "id": n}``       the n-th container or object again (shared references, cycles)
==============================  ==================================================================

Decoding calls nothing but the constructors of builtin containers, ``object.__new__`` and
``object.__setattr__`` of this FMU's own classes, ``tuple.__new__`` of its own ``NamedTuple``
classes, and numpy's ``frombuffer`` on numeric dtypes.
A class is found only among modules already imported whose top-level package is one of
``own_packages`` (the FMU's packed library and its slave's module): nothing is ever imported, and
no function, method or foreign class can be named. Anything else is a ``StateFormatError``.
"""

from __future__ import annotations

import collections
import enum
import json
import sys
from typing import Any

__all__ = ["StateFormatError", "encode_state", "decode_state"]

_NUMERIC_KINDS = "biuf"  # numpy dtype kinds admitted: bool, signed, unsigned, float
_MAX_DEPTH = 200
_BUILTIN_VALUES = (tuple, list, dict, set, frozenset, str, bytes, int, float, collections.deque)


class StateFormatError(ValueError):
    """The bytes are not a state this codec wrote (or could have written)."""


def encode_state(value: Any, own_packages: frozenset[str]) -> bytes:
    """``value`` as UTF-8 JSON; a ``StateFormatError`` names a value it cannot hold."""
    return json.dumps(_Encoder(own_packages).encode(value), separators=(",", ":")).encode("utf-8")


def decode_state(data: bytes, own_packages: frozenset[str]) -> Any:
    """The value ``encode_state`` wrote as ``data``; refuses (``StateFormatError``) anything else."""
    try:
        tree = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError) as error:
        raise StateFormatError(f"the state is not JSON: {error}") from None
    return _Decoder(own_packages).decode(tree, 0)


def _is_named_tuple(cls: type) -> bool:
    """A ``NamedTuple`` class: a direct subclass of ``tuple`` with its field names."""
    return cls.__mro__[1] is tuple and isinstance(getattr(cls, "_fields", None), tuple)


def _numpy():
    """numpy if the FMU already uses it (a state never imports a module)."""
    return sys.modules.get("numpy")


class _Encoder:
    def __init__(self, own_packages: frozenset[str]) -> None:
        self.own = own_packages
        self.ids: dict[int, int] = {}
        self.keep: list[Any] = []  # holds encoded objects alive so their id() stays unique

    def _shared(self, value: Any) -> dict | None:
        known = self.ids.get(id(value))
        if known is not None:
            return {"$": "ref", "id": known}
        self.ids[id(value)] = len(self.ids)
        self.keep.append(value)
        return None

    def encode(self, value: Any) -> Any:
        kind = type(value)
        if value is None or kind in (bool, int, float, str):
            return value
        ref = self._shared(value)
        if ref is not None:
            return ref
        if kind is list:
            return [self.encode(v) for v in value]
        if kind in (tuple, set, frozenset):
            items = value if kind is tuple else sorted(value, key=repr)
            return {"$": kind.__name__, "v": [self.encode(v) for v in items]}
        if kind is dict:
            return {"$": "dict", "v": [[self.encode(k), self.encode(v)] for k, v in value.items()]}
        if kind is collections.deque:
            return {"$": "deque", "maxlen": value.maxlen, "v": [self.encode(v) for v in value]}
        np = _numpy()
        if np is not None:
            if kind is np.ndarray:
                if value.dtype.kind not in _NUMERIC_KINDS or value.dtype.fields is not None:
                    raise StateFormatError(f"an array of dtype {value.dtype} cannot be stored")
                return {"$": "ndarray", "dtype": value.dtype.str, "shape": list(value.shape),
                        "data": np.ascontiguousarray(value).tobytes().hex()}
            if isinstance(value, np.generic):
                if value.dtype.kind not in _NUMERIC_KINDS:
                    raise StateFormatError(f"a numpy scalar of dtype {value.dtype} cannot be stored")
                return {"$": "npscalar", "dtype": value.dtype.str, "data": value.tobytes().hex()}
            if kind is np.random.Generator:
                bit_generator = value.bit_generator
                if type(bit_generator) is not np.random.PCG64:
                    raise StateFormatError(f"a {type(bit_generator).__name__} generator cannot be stored")
                return {"$": "rng", "state": self.encode(bit_generator.state)}
        module, name = kind.__module__, kind.__qualname__
        if module.split(".")[0] not in self.own:
            raise StateFormatError(f"a {module}.{name} cannot be stored (not a class of this FMU)")
        if isinstance(value, enum.Enum):
            return {"$": "enum", "class": f"{module}:{name}", "v": self.encode(value.value)}
        if _is_named_tuple(kind):
            return {"$": "namedtuple", "class": f"{module}:{name}", "v": [self.encode(v) for v in value]}
        if isinstance(value, _BUILTIN_VALUES):  # a NamedTuple, a dict subclass: its content is not attributes
            raise StateFormatError(f"a {module}.{name} (a {kind.__mro__[1].__name__} subclass) cannot be stored")
        return {"$": "object", "class": f"{module}:{name}",
                "v": [[attr, self.encode(v)] for attr, v in _attributes(value)]}


def _attributes(value: Any) -> list[tuple[str, Any]]:
    """An instance's attributes: its ``__dict__`` and every filled slot of its classes."""
    out = list(vars(value).items()) if hasattr(value, "__dict__") else []
    for cls in type(value).__mro__:
        slots = cls.__dict__.get("__slots__", ())
        for slot in (slots,) if isinstance(slots, str) else slots:
            if slot not in ("__dict__", "__weakref__") and hasattr(value, slot):
                out.append((slot, getattr(value, slot)))
    return out


class _Decoder:
    def __init__(self, own_packages: frozenset[str]) -> None:
        self.own = own_packages
        self.made: list[Any] = []

    def _register(self) -> int:
        self.made.append(None)
        return len(self.made) - 1

    def decode(self, node: Any, depth: int) -> Any:
        if depth > _MAX_DEPTH:
            raise StateFormatError("the state is nested deeper than any state of this FMU")
        kind = type(node)
        if node is None or kind in (bool, int, float, str):
            return node
        if kind is list:
            slot = self._register()
            out: list = []
            self.made[slot] = out
            out.extend(self.decode(v, depth + 1) for v in node)
            return out
        if kind is not dict or not isinstance(node.get("$"), str):
            raise StateFormatError("a node of the state is neither a value nor a tagged object")
        tag = node["$"]
        if tag == "ref":
            index = node.get("id")
            if type(index) is not int or not 0 <= index < len(self.made) or self.made[index] is None:
                raise StateFormatError(f"the state refers to an object it has not defined ({index!r})")
            return self.made[index]
        handler = getattr(self, f"_{tag}", None)
        if handler is None or tag.startswith("_"):
            raise StateFormatError(f"unknown node {tag!r} in the state")
        return handler(node, depth + 1)

    def _items(self, node: dict, depth: int) -> list:
        items = node.get("v")
        if type(items) is not list:
            raise StateFormatError(f"a {node['$']} of the state has no item list")
        return [self.decode(v, depth) for v in items]

    def _immutable(self, node: dict, depth: int, make: type) -> Any:
        slot = self._register()
        try:
            value = make(self._items(node, depth))
        except TypeError as error:  # an unhashable member of a set
            raise StateFormatError(f"a {make.__name__} of the state: {error}") from None
        self.made[slot] = value
        return value

    def _tuple(self, node: dict, depth: int) -> tuple:
        return self._immutable(node, depth, tuple)

    def _set(self, node: dict, depth: int) -> set:
        return self._immutable(node, depth, set)

    def _frozenset(self, node: dict, depth: int) -> frozenset:
        return self._immutable(node, depth, frozenset)

    def _dict(self, node: dict, depth: int) -> dict:
        slot = self._register()
        out: dict = {}
        self.made[slot] = out
        for pair in self._pairs(node):
            key = self.decode(pair[0], depth)
            try:
                out[key] = self.decode(pair[1], depth)
            except TypeError:
                raise StateFormatError("a dictionary of the state has an unhashable key") from None
        return out

    @staticmethod
    def _pairs(node: dict) -> list:
        pairs = node.get("v")
        if type(pairs) is not list or not all(type(p) is list and len(p) == 2 for p in pairs):
            raise StateFormatError(f"a {node['$']} of the state has no list of pairs")
        return pairs

    def _deque(self, node: dict, depth: int) -> collections.deque:
        maxlen = node.get("maxlen")
        if maxlen is not None and (type(maxlen) is not int or maxlen < 0):
            raise StateFormatError("a deque of the state has an invalid maxlen")
        slot = self._register()
        out: collections.deque = collections.deque(maxlen=maxlen)
        self.made[slot] = out
        out.extend(self._items(node, depth))
        return out

    def _dtype(self, node: dict):
        np = _numpy()
        if np is None:
            raise StateFormatError("the state holds numpy values; this FMU does not use numpy")
        text = node.get("dtype")
        if type(text) is not str or len(text) > 8:
            raise StateFormatError("a numpy value of the state has no dtype")
        try:
            dtype = np.dtype(text)
        except TypeError:
            raise StateFormatError(f"a numpy value of the state has dtype {text!r}") from None
        if dtype.kind not in _NUMERIC_KINDS or dtype.fields is not None:
            raise StateFormatError(f"a numpy value of the state has a non-numeric dtype {text!r}")
        return np, dtype

    @staticmethod
    def _bytes(node: dict) -> bytes:
        try:
            return bytes.fromhex(node["data"])
        except (KeyError, TypeError, ValueError):
            raise StateFormatError("a numpy value of the state has no hexadecimal data") from None

    def _ndarray(self, node: dict, depth: int):
        np, dtype = self._dtype(node)
        shape = node.get("shape")
        if type(shape) is not list or not all(type(n) is int and n >= 0 for n in shape) or len(shape) > 32:
            raise StateFormatError("an array of the state has an invalid shape")
        data = self._bytes(node)
        count = 1
        for n in shape:
            count *= n
        if len(data) != count * dtype.itemsize:
            raise StateFormatError(f"an array of the state has {len(data)} bytes for shape {shape} of {dtype}")
        slot = self._register()
        value = np.frombuffer(data, dtype=dtype).reshape(shape).copy()
        self.made[slot] = value
        return value

    def _npscalar(self, node: dict, depth: int):
        np, dtype = self._dtype(node)
        data = self._bytes(node)
        if len(data) != dtype.itemsize:
            raise StateFormatError(f"a numpy scalar of the state has {len(data)} bytes for {dtype}")
        slot = self._register()
        value = np.frombuffer(data, dtype=dtype)[0]
        self.made[slot] = value
        return value

    def _rng(self, node: dict, depth: int):
        np = _numpy()
        if np is None:
            raise StateFormatError("the state holds a numpy generator; this FMU does not use numpy")
        slot = self._register()
        state = self.decode(node.get("state"), depth)
        bit_generator = np.random.PCG64()
        try:
            bit_generator.state = state
        except (TypeError, ValueError, KeyError) as error:
            raise StateFormatError(f"a random generator of the state: {error}") from None
        value = np.random.Generator(bit_generator)
        self.made[slot] = value
        return value

    def _class(self, node: dict) -> type:
        text = node.get("class")
        if type(text) is not str or text.count(":") != 1:
            raise StateFormatError("an object of the state names no class")
        module_name, name = text.split(":")
        module = sys.modules.get(module_name)
        if module_name.split(".")[0] not in self.own or module is None:
            raise StateFormatError(f"the state names {text!r}, not a class of this FMU")
        cls = getattr(module, name, None) if name.isidentifier() else None
        if not isinstance(cls, type) or cls.__module__ != module_name or cls.__qualname__ != name:
            raise StateFormatError(f"the state names {text!r}, not a class of this FMU")
        return cls

    def _enum(self, node: dict, depth: int) -> enum.Enum:
        cls = self._class(node)
        if not issubclass(cls, enum.Enum):
            raise StateFormatError(f"{cls.__qualname__} is not an enumeration")
        slot = self._register()
        raw = self.decode(node.get("v"), depth)
        member = cls._value2member_map_.get(raw) if isinstance(raw, (int, str, float)) else None
        if member is None:
            raise StateFormatError(f"{raw!r} is not a member of {cls.__qualname__}")
        self.made[slot] = member
        return member

    def _namedtuple(self, node: dict, depth: int) -> tuple:
        cls = self._class(node)
        if not _is_named_tuple(cls):
            raise StateFormatError(f"{cls.__qualname__} is not a named tuple")
        slot = self._register()
        items = self._items(node, depth)
        if len(items) != len(cls._fields):  # type: ignore[attr-defined]
            raise StateFormatError(f"a {cls.__qualname__} of the state has {len(items)} items")
        value = tuple.__new__(cls, items)
        self.made[slot] = value
        return value

    def _object(self, node: dict, depth: int) -> Any:
        cls = self._class(node)
        if issubclass(cls, enum.Enum) or cls.__new__ is not object.__new__:
            raise StateFormatError(f"{cls.__qualname__} objects are not stored as plain objects")
        slot = self._register()
        value = object.__new__(cls)
        self.made[slot] = value
        for pair in self._pairs(node):
            attr = pair[0]
            if type(attr) is not str or not attr.isidentifier() or attr.startswith("__"):
                raise StateFormatError(f"an object of the state has an invalid attribute name {attr!r}")
            try:
                object.__setattr__(value, attr, self.decode(pair[1], depth))
            except AttributeError:
                raise StateFormatError(f"{cls.__qualname__} has no attribute {attr!r}") from None
        return value
