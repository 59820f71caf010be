"""Numpy interpreter of node-group specs (`_spec.Graph`): what Eevee/Cycles should compute.

evaluate(graph, inputs, geometry, images) -> {output name: array}
  inputs:   {interface input name: float array (P,) or colour/vector array (P, 3)}; missing
            ones take the socket default
  geometry: {"Normal", "Incoming", "Position": (P, 3)} world-space unit vectors (Incoming points
            from the surface towards the viewer, as Blender's Geometry node)
  images:   {image key: (H, W, 4) float array, Blender orientation (row 0 = bottom)}
Floats are (P,), vectors and colours (P, 3); a shader output is its emitted radiance (P, 3).

Semantics follow Blender's GLSL/SVM node code (Blender 4.2-5.0): safe division and normalisation
return 0, Math use_clamp clamps to [0, 1], Closest returns texel floor(u W) clamped to the edge,
Environment Texture Linear is bilinear with texel centres at (i + 0.5) / W, wrapping in u and
clamping in v, with u = 0.5 - atan2(y, x) / (2 pi), v = 0.5 + atan2(z, hypot(x, y)) / pi.
Implicit conversions: only float -> vector/colour (broadcast), as the specs never rely on the
engine-specific vector -> float conversion (it raises here).
"""

from __future__ import annotations

import numpy as np

from ._spec import Ref

FLOAT, VECTOR, SHADER = "float", "vector", "shader"

_INPUT_TYPES = {
    "math": lambda ident: FLOAT,
    "vmath": lambda ident: FLOAT if ident == "Scale" else VECTOR,
    "mix": lambda ident: FLOAT if ident == "Factor_Float" else VECTOR,
    "sepxyz": lambda ident: VECTOR,
    "combxyz": lambda ident: FLOAT,
    "sepcolor": lambda ident: VECTOR,
    "combcolor": lambda ident: FLOAT,
    "teximage": lambda ident: VECTOR,
    "texenv": lambda ident: VECTOR,
    "emission": lambda ident: FLOAT if ident == "Strength" else VECTOR,
}


def _safe_div(a, b):
    ok = b != 0
    return np.where(ok, a / np.where(ok, b, 1.0), 0.0)


def _wrap(a, hi, lo):
    rng = hi - lo
    ok = rng != 0
    return np.where(ok, a - rng * np.floor(_safe_div(a - lo, rng)), lo)


def _pow(a, b):
    ok = (a >= 0) | (np.floor(b) == b)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.power(np.where(ok, a, 0.0), b)
    return np.where(ok & np.isfinite(out), out, 0.0)


def _log(a, b):
    """Blender's Math LOGARITHM: log(a) / log(b), 0 unless a > 0 and b > 0 (GLSL and SVM)."""
    ok = (a > 0) & (b > 0)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = _safe_div(np.log(np.where(ok, a, 1.0)), np.log(np.where(ok, b, 2.0)))
    return np.where(ok, out, 0.0)


MATH = {
    "ADD": lambda a, b, c: a + b,
    "SUBTRACT": lambda a, b, c: a - b,
    "MULTIPLY": lambda a, b, c: a * b,
    "DIVIDE": lambda a, b, c: _safe_div(a, b),
    "MULTIPLY_ADD": lambda a, b, c: a * b + c,
    "POWER": lambda a, b, c: _pow(a, b),
    "SQRT": lambda a, b, c: np.sqrt(np.maximum(a, 0.0)),
    "ABSOLUTE": lambda a, b, c: np.abs(a),
    "MINIMUM": lambda a, b, c: np.minimum(a, b),
    "MAXIMUM": lambda a, b, c: np.maximum(a, b),
    "LESS_THAN": lambda a, b, c: (a < b).astype(np.float64),
    "GREATER_THAN": lambda a, b, c: (a > b).astype(np.float64),
    "FLOOR": lambda a, b, c: np.floor(a),
    "FRACT": lambda a, b, c: a - np.floor(a),
    "WRAP": _wrap,
    "ARCTAN2": lambda a, b, c: np.arctan2(a, b),
    "LOGARITHM": lambda a, b, c: _log(a, b),
    "TANGENT": lambda a, b, c: np.tan(a),
    "COSINE": lambda a, b, c: np.cos(a),
    "SINE": lambda a, b, c: np.sin(a),
    "ARCSINE": lambda a, b, c: np.where(np.abs(a) <= 1.0, np.arcsin(np.clip(a, -1, 1)), 0.0),
}


def _dot(a, b):
    return np.sum(a * b, axis=-1)


def _normalize(a):
    n = np.sqrt(_dot(a, a))[..., None]
    return _safe_div(a, n)


VMATH = {
    "ADD": lambda a, b, c, s: a + b,
    "SUBTRACT": lambda a, b, c, s: a - b,
    "MULTIPLY": lambda a, b, c, s: a * b,
    "DIVIDE": lambda a, b, c, s: _safe_div(a, b),
    "MULTIPLY_ADD": lambda a, b, c, s: a * b + c,
    "SCALE": lambda a, b, c, s: a * s[..., None],
    "DOT_PRODUCT": lambda a, b, c, s: _dot(a, b),
    "CROSS_PRODUCT": lambda a, b, c, s: np.cross(a, b),
    "LENGTH": lambda a, b, c, s: np.sqrt(_dot(a, a)),
    "NORMALIZE": lambda a, b, c, s: _normalize(a),
    "ABSOLUTE": lambda a, b, c, s: np.abs(a),
    "MINIMUM": lambda a, b, c, s: np.minimum(a, b),
    "MAXIMUM": lambda a, b, c, s: np.maximum(a, b),
    "FLOOR": lambda a, b, c, s: np.floor(a),
}


def _as(value, kind, n):
    """Convert a value to float (n,) or vector (n, 3) following Blender's implicit rules.

    Tuples and lists are constants (a vector, or a colour whose alpha is dropped)."""
    if isinstance(value, (tuple, list)):
        if kind == FLOAT:
            raise TypeError(f"a vector constant {value!r} feeds a float socket")
        return np.broadcast_to(np.asarray(value[:3], dtype=np.float64), (n, 3))
    v = np.asarray(value, dtype=np.float64)
    if kind == FLOAT:
        if v.ndim == 0:
            return np.full(n, float(v))
        if v.ndim == 1 and v.shape[0] == n:
            return v
        raise TypeError(f"a vector/colour value feeds a float socket (shape {v.shape})")
    if v.ndim == 0:
        return np.full((n, 3), float(v))
    if v.ndim == 1:
        return np.repeat(v[:, None], 3, axis=1)
    return v[..., :3]


def closest(image, uv):
    """Image Texture Closest + EXTEND at uv (n, 2): (rgb (n, 3), alpha (n,))."""
    h, w = image.shape[:2]
    x = np.clip(np.floor(uv[:, 0] * w), 0, w - 1).astype(np.int64)
    y = np.clip(np.floor(uv[:, 1] * h), 0, h - 1).astype(np.int64)
    t = image[y, x]
    return t[:, :3], (t[:, 3] if t.shape[1] > 3 else np.ones(len(x)))


def equirect_uv(d):
    """Blender's equirect mapping of directions (n, 3) -> (u, v)."""
    u = 0.5 - np.arctan2(d[:, 1], d[:, 0]) / (2.0 * np.pi)
    v = 0.5 + np.arctan2(d[:, 2], np.hypot(d[:, 0], d[:, 1])) / np.pi
    return u, v


def environment_closest(image, d):
    """Environment Texture Closest, equirect: texel floor(u W), floor(v H) (wrap u, clamp v)."""
    h, w = image.shape[:2]
    u, v = equirect_uv(d)
    x = np.mod(np.floor(u * w), w).astype(np.int64)
    y = np.clip(np.floor(v * h), 0, h - 1).astype(np.int64)
    return image[y, x, :3]


def environment_linear(image, d):
    """Environment Texture Linear, equirect: bilinear, wrap in u, clamp in v -> (n, 3)."""
    h, w = image.shape[:2]
    u, v = equirect_uv(d)
    tx, ty = u * w - 0.5, np.clip(v * h - 0.5, 0.0, h - 1.0)
    i0 = np.floor(tx)
    fx = (tx - i0)[:, None]
    i0 = np.mod(i0, w).astype(np.int64)
    i1 = (i0 + 1) % w
    j0 = np.clip(np.floor(ty), 0, max(h - 2, 0)).astype(np.int64)
    j1 = np.minimum(j0 + 1, h - 1)
    fy = (ty - j0)[:, None]
    img = image[..., :3]
    a = img[j0, i0] * (1 - fx) + img[j0, i1] * fx
    b = img[j1, i0] * (1 - fx) + img[j1, i1] * fx
    return a * (1 - fy) + b * fy


def evaluate(graph, inputs, geometry, images):
    """Evaluate `graph` per point; see the module docstring."""
    n = len(next(iter(geometry.values())))
    env = {}
    for sock in graph.inputs:
        kind = FLOAT if sock.kind == "float" else VECTOR
        value = inputs.get(sock.name, sock.default)
        if value is None:
            value = 0.0
        env[("__in__", sock.name)] = _as(value, kind, n)

    def get(src, kind):
        if isinstance(src, Ref):
            return _as(env[(src.node, src.socket)], kind, n)
        return _as(src, kind, n)

    for node in graph.nodes:
        if node.kind == "group":
            sub = graph.subgroups[node.group]
            sub_in = {}
            for sock in sub.inputs:
                if sock.name in node.inputs:
                    sub_in[sock.name] = get(
                        node.inputs[sock.name], FLOAT if sock.kind == "float" else VECTOR
                    )
            out = evaluate(sub, sub_in, geometry, images)
            for name, val in out.items():
                env[(node.id, name)] = val
            continue
        types = _INPUT_TYPES.get(node.kind)
        ins = {k: get(v, types(k)) for k, v in node.inputs.items()} if types else {}
        for name, val in _eval_node(node, ins, geometry, images, n).items():
            env[(node.id, name)] = val

    outputs = {}
    for sock in graph.outputs:
        src = graph.links_out.get(sock.name, 0.0)
        kind = FLOAT if sock.kind == "float" else VECTOR
        outputs[sock.name] = get(src, kind)
    return outputs


def _image(images, key):
    if key not in images:
        raise KeyError(f"no image for key {key!r}")
    return np.asarray(images[key], dtype=np.float64)


def _eval_node(node, ins, geometry, images, n):
    k = node.kind
    if k == "math":
        a, b, c = ins["Value"], ins["Value_001"], ins["Value_002"]
        out = MATH[node.op](a, b, c)
        if node.props.get("use_clamp"):
            out = np.clip(out, 0.0, 1.0)
        return {"Value": out}
    if k == "vmath":
        s = ins.get("Scale", np.ones(n))
        out = VMATH[node.op](ins["Vector"], ins["Vector_001"], ins["Vector_002"], s)
        key = "Value" if out.ndim == 1 else "Vector"
        return {key: out}
    if k == "mix":
        f = ins["Factor_Float"][:, None]
        return {"Result_Color": ins["A_Color"] + f * (ins["B_Color"] - ins["A_Color"])}
    if k in ("sepxyz", "sepcolor"):
        v = ins["Vector" if k == "sepxyz" else "Color"]
        names = ("X", "Y", "Z") if k == "sepxyz" else ("Red", "Green", "Blue")
        return {name: v[:, i] for i, name in enumerate(names)}
    if k == "combxyz":
        return {"Vector": np.stack([ins["X"], ins["Y"], ins["Z"]], axis=-1)}
    if k == "combcolor":
        return {"Color": np.stack([ins["Red"], ins["Green"], ins["Blue"]], axis=-1)}
    if k == "teximage":
        rgb, alpha = closest(_image(images, node.props["image"]), ins["Vector"][:, :2])
        return {"Color": rgb, "Alpha": alpha}
    if k == "texenv":
        img = _image(images, node.props["image"])
        if node.props.get("interpolation", "Linear") == "Closest":
            return {"Color": environment_closest(img, ins["Vector"])}
        return {"Color": environment_linear(img, ins["Vector"])}
    if k == "geometry":
        return {s: np.asarray(geometry[s], np.float64) for s in geometry}
    if k == "emission":
        return {"Emission": ins["Color"] * ins["Strength"][:, None]}
    raise ValueError(f"the numpy interpreter has no node kind {k!r}")
