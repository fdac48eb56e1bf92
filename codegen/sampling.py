"""Seeded instances of any model's NLP, from its export and a small per-model file.

A model file (`codegen/models/<name>.json`, codegen/README.md "Model files") gives the values
of the parameters, a box for the initial state and, when the model has obstacles, how they are
placed around the state and how they move. An instance is one initial state, one parameter
vector, stage parameters (zero) and the obstacles of every stage. Its class says how close the
nearest obstacle starts, as the value of the model's barriers at the initial state:

- `free`: no obstacles (a model without any);
- `open`: every obstacle has barrier >= 1.0;
- `near`: one obstacle in [0.3, 1.0], the others >= 0.3;
- `collision`: one obstacle in [0, 0.4] moving at the state, the others >= 0.3;
- `inside`: as `collision`, in [-0.15, -0.02]: the start violates the barrier.
"""

import math
import zlib

import numpy as np

# Barrier range of the nearest obstacle per class, and of every other obstacle.
BANDS = {
    "open": ((1.0, math.inf), 1.0),
    "near": ((0.3, 1.0), 0.3),
    "collision": ((0.0, 0.4), 0.3),
    "inside": ((-0.15, -0.02), 0.3),
}
# Probability that an obstacle moves at the state rather than in a random direction: the
# nearest one (by class), and the others.
TOWARD = {"open": 0.2, "near": 0.5, "collision": 1.0, "inside": 1.0}
TOWARD_OTHERS = 0.2
TRIES = 20000


class ModelFileError(ValueError):
    """A model file that does not fit its export."""


def seed_of(name):
    """The seed of a model's stream: CRC32 of its name."""
    return zlib.crc32(name.encode()) & 0x7FFFFFFF


def param_values(export, config):
    """The nominal parameter vector: the model file's value, else the export's default."""
    given = config.get("params", {})
    names = [q["name"] for q in export["params"]]
    unknown = sorted(set(given) - set(names))
    if unknown:
        raise ModelFileError(f"params {unknown} are not parameters of {export['name']}")
    values = []
    for q in export["params"]:
        v = given.get(q["name"], q["default"])
        if v is None:
            raise ModelFileError(f"parameter {q['name']} has no default: give it in params")
        values.append(float(v))
    return values


class Sampler:
    """Draws the instances of one model; `nlp` is its `twin.Nlp`."""

    def __init__(self, name, export, config, nlp):
        self.name = name
        self.export = export
        self.config = config
        self.nlp = nlp
        self.L = nlp.L
        self.seed = seed_of(name)
        self.rng = np.random.default_rng(self.seed)
        self.p0 = param_values(export, config)
        self.param_names = [q["name"] for q in export["params"]]
        self.box = self._state_box()
        self.obs = config.get("obstacles")
        if self.L.M and not self.obs:
            raise ModelFileError(f"{name} has {self.L.M} obstacles: the model file needs "
                                 "an `obstacles` section")
        if self.obs:
            self._check_obstacles()
        self.barriers = sorted({s["barrier_name"] for s in export["safety"]})
        self._h = [nlp.fn[f"barrier:{b}"] for b in self.barriers]
        self._state_rows = nlp.fn.get("state_path")

    # ---- checks of the model file ---------------------------------------------------------
    def _state_box(self):
        box = self.config.get("state", {})
        states = self.export["states"]
        missing = [s for s in states if s not in box]
        extra = sorted(set(box) - set(states))
        if missing or extra:
            raise ModelFileError(f"state box: missing {missing}, unknown {extra}")
        return [tuple(map(float, box[s])) for s in states]

    def _check_obstacles(self):
        fields = self.export["obstacle_fields"]
        pos = self.obs.get("position", {})
        fixed = self.obs.get("fixed", {})
        covered = set(pos) | set(fixed)
        if covered != set(fields):
            raise ModelFileError(f"obstacle fields {fields}: `position` and `fixed` give "
                                 f"{sorted(covered)}")
        bad = [s for s in pos.values() if s not in self.export["states"]]
        if bad:
            raise ModelFileError(f"obstacle positions refer to unknown states {bad}")
        if self.obs.get("speed") and self.obs.get("dt") not in self.param_names:
            raise ModelFileError("moving obstacles need `dt`, the name of the time step "
                                 "parameter")

    # ---- drawing --------------------------------------------------------------------------
    def params(self):
        p = list(self.p0)
        for name, options in self.config.get("choices", {}).items():
            p[self.param_names.index(name)] = float(options[int(self.rng.integers(len(options)))])
        return p

    def state(self, p):
        """An initial state in the box that keeps the state bounds and state path rows."""
        lb, ub = self.nlp.numeric_bounds(p)
        L = self.L
        for _ in range(TRIES):
            x = np.array([self.rng.uniform(lo, hi) for lo, hi in self.box])
            if self._state_rows is not None:
                zeros = np.zeros
                c = self._state_rows(x, zeros(L.nu), p, zeros(L.ns), zeros(L.no))
                if np.min(np.array(c.full())) < 0:
                    continue
            xs = slice(L.x_off(1), L.x_off(1) + L.nx)  # the state bounds hold from k = 1
            if np.any(x < np.array(lb[xs])) or np.any(x > np.array(ub[xs])):
                continue
            return x
        raise ModelFileError(f"{self.name}: no initial state in the box keeps the state rows")

    def barrier(self, x, p, o):
        """The smallest barrier value of the model at state `x` for obstacle `o`."""
        L = self.L
        z = np.zeros
        return min(float(h(x, z(L.nu), p, z(L.ns), o)) for h in self._h)

    def obstacle(self, x, p, band, toward):
        """One obstacle (fields in export order) with barrier in `band` at `x`, and the
        velocity of its position fields."""
        fields = self.export["obstacle_fields"]
        pos = self.obs.get("position", {})
        fixed = self.obs.get("fixed", {})
        world = self.obs.get("world", {})
        spread = float(self.obs.get("spread", 5.0))
        states = self.export["states"]
        centre = {f: x[states.index(s)] for f, s in pos.items()}
        for _ in range(TRIES):
            o = []
            for f in fields:
                if f in fixed:
                    o.append(float(fixed[f]))
                else:
                    o.append(centre[f] + self.rng.uniform(-spread, spread))
            if any(not lo <= o[fields.index(f)] <= hi for f, (lo, hi) in world.items()):
                continue
            h = self.barrier(x, p, o)
            if band[0] <= h <= band[1]:
                return o, self.velocity(o, centre, toward)
        raise ModelFileError(f"{self.name}: no obstacle within {spread} of the state has a "
                             f"barrier in {band}")

    def velocity(self, o, centre, toward):
        """A velocity of the position fields: at the state (speed 0.5-1 of the top speed, within
        0.3 rad) or in a uniform direction."""
        lo, hi = self.obs.get("speed", [0.0, 0.0])
        fields = self.export["obstacle_fields"]
        keys = list(centre)
        if toward and hi > 0:
            d = np.array([centre[f] - o[fields.index(f)] for f in keys])
            d = d / max(np.linalg.norm(d), 1e-12)
            d = d + self.rng.normal(0.0, 0.3 / math.sqrt(len(keys)), len(keys))
            speed = self.rng.uniform(lo + 0.5 * (hi - lo), hi)
        else:
            d = self.rng.normal(0.0, 1.0, len(keys))
            speed = self.rng.uniform(lo, hi)
        d = d / max(np.linalg.norm(d), 1e-12)
        return dict(zip(keys, (speed * d).tolist()))

    def sample(self, category):
        """One instance of class `category`."""
        L = self.L
        p = self.params()
        x = self.state(p)
        placed = []
        if L.M:
            if category not in BANDS:
                raise ModelFileError(f"class {category!r} needs a model without obstacles")
            (first, rest) = BANDS[category]
            placed.append(self.obstacle(x, p, first, self.rng.uniform() < TOWARD[category]))
            for _ in range(L.M - 1):
                placed.append(self.obstacle(x, p, (rest, math.inf),
                                            self.rng.uniform() < TOWARD_OTHERS))
            order = self.rng.permutation(L.M)
            placed = [placed[i] for i in order]
        elif category != "free":
            raise ModelFileError(f"{self.name} has no obstacles: its only class is `free`")
        dt = p[self.param_names.index(self.obs["dt"])] if self.obs and self.obs.get("dt") else 0.0
        fields = self.export["obstacle_fields"]
        obstacles = [[[o[j] + k * dt * v.get(f, 0.0) for j, f in enumerate(fields)]
                      for o, v in placed] for k in range(L.N + 1)]
        return {
            "category": category,
            "x_init": [float(v) for v in x],
            "p": p,
            "p_named": dict(zip(self.param_names, p)),
            "s": [[0.0] * L.ns for _ in range(L.N + 1)],
            "obstacles": obstacles,
            "h0_min": min((self.barrier(x, p, o) for o, _ in placed), default=None),
        }

    # ---- ranges of the derivative checks --------------------------------------------------
    def check_ranges(self):
        """Per leaf kind, a `[lo, hi]` per component for random points of the derivative checks:
        the state box, the input bounds at the nominal parameters (else [-1, 1]), the nominal
        parameters +-50 % (+-0.5 around zero), stage parameters [-1, 1], obstacle positions the
        mapped state's range widened by the spread, other obstacle fields +-50 %."""
        L, ex = self.L, self.export

        def around(v):
            return [v - 0.5, v + 0.5] if v == 0 else sorted([0.5 * v, 1.5 * v])

        lb, ub = self.nlp.numeric_bounds(self.p0)
        u = []
        for j in range(L.nu):
            lo, hi = lb[L.u_off(0) + j], ub[L.u_off(0) + j]
            u.append([lo if math.isfinite(lo) else -1.0, hi if math.isfinite(hi) else 1.0])
        o = []
        if self.obs:
            spread = float(self.obs.get("spread", 5.0))
            for f in ex["obstacle_fields"]:
                if f in self.obs.get("position", {}):
                    lo, hi = self.box[ex["states"].index(self.obs["position"][f])]
                    o.append([lo - spread, hi + spread])
                else:
                    o.append(around(float(self.obs["fixed"][f])))
        return {
            "x": [list(b) for b in self.box],
            "u": u,
            "p": [around(v) for v in self.p0],
            "s": [[-1.0, 1.0] for _ in range(L.ns)],
            "o": o,
        }

    def plan(self):
        """The classes of the first instances, shuffled."""
        plan = [c for c, k in self.config.get("classes", {}).items() for _ in range(int(k))]
        if not plan:
            raise ModelFileError(f"{self.name}: `classes` asks for no instance")
        order = self.rng.permutation(len(plan))
        return [plan[i] for i in order]


def stage_point(rng, ranges, nout=None):
    """Random `x, u, p, s, o` (and `w` when `nout` is given) within `check_ranges()`."""
    draw = [np.array([rng.uniform(lo, hi) for lo, hi in ranges[k]]) for k in "xupso"]
    if nout is not None:
        draw.append(rng.uniform(-1.0, 1.0, nout))
    return draw

