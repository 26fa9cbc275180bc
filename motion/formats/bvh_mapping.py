"""Map any humanoid BVH skeleton onto the 22 SMPL joints by its topology, helped by its names.

Used for files that no name table (`motion.formats.bvh_skeletons.NAME_TABLES`) covers:
prefixed or unusual names, a single spine joint, no neck or collars, extra finger, toe, twist,
roll and end joints, arms on the neck (3ds Max Biped), a reference root above the hips.

1. Names. A joint name without namespace and rig prefix is split into words (camelCase and
   separators); a side word (``Left``, ``L``, ``_r``, ``.R``) gives its side, the rest a body
   part (`parse_joint_name`), or marks it as an extra joint (finger, twist/roll, end/nub/top)
   that no chain uses.
2. Limbs. A limb pair is two children of one joint whose principal chains (each step to the
   child that reaches farthest) mirror each other in the rest pose and reach at least a fifth
   of the skeleton. The legs are a pair below the arms: the arms hang off the legs' joint's
   branch that is neither leg. The head chain is the farthest-reaching other branch of the
   arms' joint (down to the joint named head, if one is).
3. Roles along a limb. Joints coincident with the previous one on the chain (CMU's
   ``LHipJoint``) and extra joints are dropped; named joints take their role (an arm's
   ``Shoulder`` is the collar when an upper arm follows it), unnamed ones fill the free roles
   in chain order; an unnamed arm ends at its first joint with three or more children (a hand)
   or at its fourth joint. A leg without a toe uses its ankle's End Site, else a toe estimated
   from the ankle's rotation and the HumanML3D foot.
4. Spine. The arms' joint is spine3 (the neck where its name says so, as in Biped); the
   trunk joints below it and the head-chain joints below the head take spine1, spine2 and the
   neck by their fraction of arc length, matched to the HumanML3D target skeleton's; a slot
   no joint fits is left to `map_to_smpl`, which interpolates it along its chain.
5. Sides. From the names when the two chains of a pair name different sides; else from the
   rest pose and the motion (left is up x forward, forward the feet or the knees' bend; the arm
   on the left leg's side is left); else the first chain in the file is left.

Refused, naming what is missing, are only skeletons without two legs (hip-knee-ankle), two
arms (shoulder-elbow-wrist) or a head.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from itertools import combinations
from pathlib import Path

import numpy as np

from motion.errors import MotionInputError
from motion.formats.bvh_skeletons import SkeletonMatch, strip_rig_prefix, target_depths
from motion.skeleton import JOINT_INDEX, target_skeleton_positions

CONVENTION = "topology"
LEG = "leg chain (hip-knee-ankle)"
ARM = "arm chain (shoulder-elbow-wrist)"
HEAD = "head chain (neck-head)"

_MIRROR_TOLERANCE = 0.25  # worst mirrored-sample distance, as a share of the chain length
_MIN_LIMB_REACH = 0.2  # a limb reaches at least this share of the skeleton's reach
_MAX_REACH_RATIO = 1.5
_COINCIDENT = 1e-4  # of the skeleton's reach
_MIRROR_SAMPLES = 8
_MISSING_SLOT_COST = 0.25**2  # a spine slot is left empty rather than miss by > 25 % of arc
_HAND_CHILDREN = 3

_SIDE_WORDS = {"l": "left", "left": "left", "lft": "left", "r": "right", "right": "right",
               "rt": "right", "rgt": "right"}
_END_WORDS = {"end", "nub", "top", "tip", "site", "null", "endsite"}
# (part, words): the first rule with a word inside the name's side-free key wins.
_PART_RULES: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("twist", ("twist", "roll")),
    ("finger", ("thumb", "index", "middle", "ring", "pinky", "pinkie", "little", "finger",
                "carpal", "digit")),
    ("toe", ("toe", "ball")),
    ("ankle", ("ankle",)),
    ("foot", ("foot",)),  # the ankle, or the toe after an ankle (SMPL's left_ankle, left_foot)
    ("elbow", ("forearm", "lowerarm", "lowarm", "elbow")),
    ("upper_arm", ("upperarm", "uparm", "humerus", "shldr")),
    ("collar", ("clavicle", "collar", "scapula")),
    ("shoulder", ("shoulder",)),
    ("upper_arm", ("arm",)),
    ("wrist", ("hand", "wrist", "palm")),
    ("hip", ("upleg", "thigh", "upperleg", "femur")),
    ("knee", ("knee", "calf", "shin", "lowerleg", "lowleg", "leg")),
    ("hip", ("hip", "pelvis")),  # "pelvis" when no side word
    ("spine", ("spine", "chest", "abdomen", "torso", "back", "waist", "lumbar", "thorax")),
    ("neck", ("neck",)),
    ("head", ("head", "skull")),
)
_EXTRA_PARTS = frozenset({"twist", "finger", "end"})
_LEG_ROLES = ("hip", "knee", "ankle", "foot")
_ARM_ROLES = ("collar", "shoulder", "elbow", "wrist")
_LEG_PARTS = {"hip": "hip", "knee": "knee", "ankle": "ankle", "toe": "foot"}
_AMBIGUOUS = {"foot": ("ankle", "ankle", "toe"), "shoulder": ("upper_arm", "collar", "upper_arm")}
_ARM_PARTS = {"collar": "collar", "upper_arm": "shoulder", "elbow": "elbow", "wrist": "wrist"}
_WORD = re.compile(r"[A-Z]+(?=[A-Z][a-z])|[A-Z]?[a-z]+|[A-Z]+|\d+")


@dataclass(frozen=True)
class SourceSkeleton:
    """A BVH skeleton's points: its joints in hierarchy order, then its End Sites.

    Attributes:
        names: (N,) joint names; End Sites are named ``"<joint> End Site"``.
        parents: (N,) parent index, -1 for the root; parents come before children.
        rest: (N, 3) rest-pose positions (OFFSETs only), file units and axes.
        num_joints: J; entries J.. are End Sites.
    """

    names: tuple[str, ...]
    parents: np.ndarray
    rest: np.ndarray
    num_joints: int


def parse_joint_name(name: str) -> tuple[str | None, str]:
    """``(side, part)`` of a joint name: side "left", "right" or None; part one of pelvis,
    spine, neck, head, hip, knee, ankle, foot (the ankle, or the toe after an ankle), toe,
    collar, shoulder (the collar before an upper arm, else the upper arm), upper_arm, elbow,
    wrist, finger, twist, end or other."""
    words = [w.lower() for w in _WORD.findall(strip_rig_prefix(name))]
    side = None
    rest = []
    for word in words:
        glued = next((s for s in ("left", "right") if word.startswith(s) and len(word) > len(s)),
                     None)
        if side is None and word in _SIDE_WORDS:
            side = _SIDE_WORDS[word]
        elif side is None and glued:
            side, word = glued, word[len(glued):]
            rest.append(word)
        else:
            rest.append(word)
    key = "".join(w for w in rest if not w.isdigit())
    if any(w in _END_WORDS for w in rest) or key.endswith(("end", "nub")):
        return side, "end"
    for part, needles in _PART_RULES:
        if any(n in key for n in needles):
            if part == "hip" and side is None:
                return None, "pelvis"
            return side, part
    return side, "other"


class _Tree:
    """Joints only (End Sites excluded): children, bone lengths and reaches in the rest pose."""

    def __init__(self, skeleton: SourceSkeleton) -> None:
        count = skeleton.num_joints
        self.names = skeleton.names
        self.parents = skeleton.parents[:count]
        self.rest = skeleton.rest[:count]
        self.children: list[list[int]] = [[] for _ in range(count)]
        self.length = np.zeros(count)
        for j in range(1, count):
            self.children[self.parents[j]].append(j)
            self.length[j] = np.linalg.norm(self.rest[j] - self.rest[self.parents[j]])
        self.reach = np.zeros(count)  # longest path from a joint down to a descendant
        for j in reversed(range(count)):
            self.reach[j] = max((self.branch(c) for c in self.children[j]), default=0.0)
        body = 0  # the first joint that branches: a reference root's offset is no body size
        while len(self.children[body]) == 1:
            body = self.children[body][0]
        self.size = float(self.reach[body])
        self.end_site = {int(skeleton.parents[e]): e
                         for e in reversed(range(count, len(skeleton.names)))}

    def branch(self, child: int) -> float:
        """How far the branch that starts with ``child`` reaches from its parent."""
        return float(self.length[child] + self.reach[child])

    def principal(self, start: int) -> list[int]:
        """The chain from ``start`` that always steps to the farthest-reaching child."""
        chain = [start]
        while self.children[chain[-1]]:
            chain.append(max(self.children[chain[-1]], key=self.branch))
        return chain

    def path(self, ancestor: int, descendant: int) -> list[int] | None:
        """Joints after ``ancestor`` down to ``descendant``; None if it is no descendant."""
        chain = [descendant]
        while chain[-1] != ancestor:
            if chain[-1] < 0:
                return None
            chain.append(int(self.parents[chain[-1]]))
        return chain[-2::-1]

    def subtree(self, start: int) -> list[int]:
        """``start`` and its descendants, breadth first."""
        out = [start]
        for j in out:
            out.extend(self.children[j])
        return out


@dataclass(frozen=True)
class _Pair:
    node: int
    first: int
    second: int
    reach: float

    @property
    def chains(self) -> tuple[int, int]:
        return self.first, self.second


def _polyline_samples(tree: _Tree, node: int, start: int, length: float) -> np.ndarray:
    points = np.vstack([tree.rest[node], tree.rest[tree.principal(start)]])
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    s = np.linspace(length / _MIRROR_SAMPLES, length, _MIRROR_SAMPLES)
    return np.stack([np.interp(s, arc, points[:, k]) for k in range(3)], axis=-1) - points[0]


def _mirror_error(tree: _Tree, node: int, a: int, b: int) -> float:
    """How far chain b is from chain a reflected through a plane through ``node`` (share of
    the chain length); inf where the two cannot be told apart."""
    length = min(tree.branch(a), tree.branch(b))
    if length <= 0:
        return np.inf
    qa, qb = (_polyline_samples(tree, node, c, length) for c in (a, b))
    normal = (qa - qb).sum(axis=0)
    norm = np.linalg.norm(normal)
    if norm < 1e-9 * length:
        return np.inf
    normal /= norm
    reflected = qa - 2.0 * (qa @ normal)[:, None] * normal
    return float(np.linalg.norm(reflected - qb, axis=1).max() / length)


def _limb_pairs(tree: _Tree) -> list[_Pair]:
    pairs = []
    for node, kids in enumerate(tree.children):
        long_kids = [c for c in kids if tree.branch(c) >= _MIN_LIMB_REACH * tree.size]
        for a, b in combinations(long_kids, 2):
            low, high = sorted((tree.branch(a), tree.branch(b)))
            mirrored = _mirror_error(tree, node, a, b) < _MIRROR_TOLERANCE
            if high <= _MAX_REACH_RATIO * low and mirrored:
                pairs.append(_Pair(node, a, b, low))
    return pairs


def _other_branches(tree: _Tree, node: int, *pairs: _Pair) -> list[int]:
    taken = {c for pair in pairs for c in pair.chains}
    return [c for c in tree.children[node] if c not in taken]


def _end_height(tree: _Tree, pair: _Pair, up: np.ndarray) -> float:
    return float(np.mean([(tree.rest[tree.principal(c)[-1]] - tree.rest[pair.node]) @ up
                          for c in pair.chains]))


def _arms_above_legs(tree: _Tree, legs: _Pair, arms: _Pair) -> bool:
    if set(legs.chains) & set(arms.chains):
        return False
    if arms.node == legs.node:  # all four limbs on one joint: the legs end farther from the head
        others = _other_branches(tree, legs.node, legs, arms)
        if not others:
            return False
        head = tree.principal(max(others, key=tree.branch))[-1]
        up = tree.rest[head] - tree.rest[legs.node]
        return _end_height(tree, legs, up) < _end_height(tree, arms, up)
    route = tree.path(legs.node, arms.node)
    return route is not None and route[0] not in legs.chains


def _legs_and_arms(tree: _Tree, pairs: list[_Pair]) -> tuple[_Pair, _Pair] | None:
    options = [(legs.reach + arms.reach, legs, arms) for legs in pairs for arms in pairs
               if arms is not legs and _arms_above_legs(tree, legs, arms)]
    if not options:
        return None
    _, legs, arms = max(options, key=lambda option: option[0])
    return legs, arms


def _chain(tree: _Tree, start: int, joints: list[int], parts: list[str],
           keep: int | None = None) -> list[int]:
    """``joints`` less extra joints and joints coincident with the previous kept one (or
    ``start``); ``keep`` replaces a joint it coincides with."""
    kept: list[int] = []
    previous = tree.rest[start]
    for j in joints:
        if parts[j] in _EXTRA_PARTS and j != keep:
            continue
        if np.linalg.norm(tree.rest[j] - previous) < _COINCIDENT * tree.size:
            if j == keep:
                kept[-1:] = [j]
            continue
        kept.append(j)
        previous = tree.rest[j]
    return kept


def _limb_roles(chain: list[int], parts: list[str], roles: tuple[str, ...],
                vocabulary: dict[str, str]) -> dict[str, int]:
    """Role -> joint: named joints first (in role order), then unnamed joints in chain order."""
    index: dict[str, int] = {}
    for i, j in enumerate(chain):
        role = vocabulary.get(parts[j])
        if role is None or role in index:
            continue
        if all(index[r] < i for r in roles[: roles.index(role)] if r in index):
            index[role] = i
    unnamed = [i for i, j in enumerate(chain) if parts[j] == "other"]
    for k, role in enumerate(roles):
        if role in index:
            continue
        low = max((index[r] for r in roles[:k] if r in index), default=-1)
        high = min((index[r] for r in roles[k + 1:] if r in index), default=len(chain))
        free = [i for i in unnamed if low < i < high and i not in index.values()]
        if free:
            index[role] = free[0]
    return {role: chain[i] for role, i in index.items()}


def _resolve(chain: list[int], parts: list[str]) -> list[str]:
    """Parts with the ambiguous words settled along the chain: ``foot`` is the toe after a
    joint named ankle, ``shoulder`` the collar before a joint named upper arm."""
    resolved = list(parts)
    for i, j in enumerate(chain):
        if parts[j] in _AMBIGUOUS:
            plain, before, after = _AMBIGUOUS[parts[j]]
            if parts[j] == "foot":
                resolved[j] = after if any(parts[k] == before for k in chain[:i]) else plain
            else:
                resolved[j] = before if any(parts[k] == after for k in chain[i + 1:]) else plain
    return resolved


def _leg_roles(chain: list[int], parts: list[str]) -> dict[str, int]:
    return _limb_roles(chain, _resolve(chain, parts), _LEG_ROLES, _LEG_PARTS)


def _arm_roles(tree: _Tree, chain: list[int], parts: list[str]) -> dict[str, int]:
    if not any(parts[j] in _ARM_PARTS or parts[j] == "shoulder" for j in chain):
        # Unnamed: the hand is the first joint with fingers, else the fourth joint.
        wrist = next((i for i in range(2, len(chain))
                      if len(tree.children[chain[i]]) >= _HAND_CHILDREN), min(len(chain) - 1, 3))
        picked = range(wrist - 3, wrist + 1)
        return {role: chain[i] for role, i in zip(_ARM_ROLES, picked) if i >= 0}
    return _limb_roles(chain, _resolve(chain, parts), _ARM_ROLES, _ARM_PARTS)


def _assign_slots(candidates: list[tuple[int, float]],
                  slots: list[tuple[str, float]]) -> dict[str, int]:
    """Order-preserving assignment of joints (index, arc fraction) to slots (name, target
    fraction) of least squared fraction error; an empty slot costs `_MISSING_SLOT_COST`."""
    best: tuple[float, dict[str, int]] = (np.inf, {})
    for k in range(min(len(candidates), len(slots)) + 1):
        for chosen in combinations(candidates, k):
            for filled in combinations(slots, k):
                cost = (len(slots) - k) * _MISSING_SLOT_COST + sum(
                    (c[1] - s[1]) ** 2 for c, s in zip(chosen, filled))
                if cost < best[0]:
                    best = (cost, {s[0]: c[0] for c, s in zip(chosen, filled)})
    return best[1]


def _fractions(tree: _Tree, route: list[int], low: int, high: int) -> dict[int, float]:
    """Arc-length fraction of each joint on ``route`` between route[low] and route[high]."""
    arc = np.concatenate([[0.0], np.cumsum(tree.length[route[1:]])])
    span = arc[high] - arc[low]
    return {j: float((arc[i] - arc[low]) / span) if span > 0 else 0.0
            for i, j in enumerate(route[low: high + 1], low)}


def _spine_roles(tree: _Tree, parts: list[str], pelvis: int, chest: int,
                 head_route: list[int], head: int) -> dict[str, int]:
    """spine1..3 and the neck between the pelvis and the head; ``chest`` is the arms' joint:
    spine3, or the neck where its name says so (Biped's clavicles hang on its neck)."""
    trunk = tree.path(pelvis, chest)
    assert trunk is not None
    to_head = head_route[: head_route.index(head) + 1]
    route = [pelvis] + trunk + to_head
    chest_role = "neck" if parts[chest] == "neck" else "spine3"
    depth = dict(zip(JOINT_INDEX, target_depths()))
    roles = {chest_role: chest}
    for joints, (a, a_role), (b, b_role) in (
        (_chain(tree, pelvis, trunk, parts, keep=chest)[:-1], (pelvis, "pelvis"),
         (chest, chest_role)),
        (_chain(tree, chest, to_head[:-1], parts), (chest, chest_role), (head, "head")),
    ):
        low, high = depth[a_role], depth[b_role]
        slots = [(n, (depth[n] - low) / (high - low))
                 for n in ("spine1", "spine2", "spine3", "neck") if low < depth[n] < high]
        fraction = _fractions(tree, route, route.index(a), route.index(b))
        roles |= _assign_slots([(j, fraction[j]) for j in joints], slots)
    return roles


def _side_votes(tree: _Tree, sides: list[str | None], start: int) -> str | None:
    votes = [sides[j] for j in tree.subtree(start) if sides[j] is not None]
    left, right = votes.count("left"), votes.count("right")
    return None if left == right else ("left" if left > right else "right")


def _first_is_left_by_names(tree: _Tree, sides: list[str | None], pair: _Pair) -> bool | None:
    first, second = (_side_votes(tree, sides, c) for c in pair.chains)
    if first is not None and first != second:
        return first == "left"
    if second is not None and first is None:
        return second == "right"
    return None


def _decide(score: float, scale: float) -> bool | None:
    return None if abs(score) <= 1e-9 * scale else score > 0


class _Frames:
    """Rest pose followed by the motion frames, for telling sides from geometry."""

    def __init__(self, rest: np.ndarray, positions: np.ndarray) -> None:
        self.points = np.concatenate([rest[None], positions], axis=0)

    def __getitem__(self, joint: int) -> np.ndarray:
        return self.points[:, joint]


def _legs_first_is_left(frames: _Frames, legs: tuple[dict[str, int], dict[str, int]],
                        pelvis: int, head: int, scale: float) -> bool | None:
    up = frames[head] - frames[pelvis]
    if all("foot" in leg for leg in legs):
        forward = sum(frames[leg["foot"]] - frames[leg["ankle"]] for leg in legs)
    else:
        forward = sum(frames[leg["knee"]] - 0.5 * (frames[leg["hip"]] + frames[leg["ankle"]])
                      for leg in legs)
    left = np.cross(up, forward)
    score = np.einsum("ta,ta->", frames[legs[0]["hip"]] - frames[legs[1]["hip"]], left)
    return _decide(float(score), scale**3 * len(frames.points))


def _arms_first_is_left(frames: _Frames, arms: tuple[dict[str, int], dict[str, int]],
                        left_hip: int, right_hip: int, scale: float) -> bool | None:
    lateral = frames[left_hip] - frames[right_hip]
    score = np.einsum("ta,ta->", frames[arms[0]["shoulder"]] - frames[arms[1]["shoulder"]],
                      lateral)
    return _decide(float(score), scale**2 * len(frames.points))


def _estimated_foot(rest: np.ndarray, roles: dict[str, int], side: str) -> tuple[float, ...]:
    """Rest-pose vector from the ankle to the toe, shaped like the HumanML3D target's foot in
    the skeleton's rest frame (up pelvis->head, left right hip->left hip)."""
    target = target_skeleton_positions()
    vectors = []
    for points, index in ((target, JOINT_INDEX), (rest, roles)):
        up = points[index["head"]] - points[index["pelvis"]]
        up /= np.linalg.norm(up)
        left = points[index["left_hip"]] - points[index["right_hip"]]
        left -= (left @ up) * up
        left /= np.linalg.norm(left)
        vectors.append((left, up, np.cross(left, up)))
    t = JOINT_INDEX
    foot = target[t[f"{side}_foot"]] - target[t[f"{side}_ankle"]]
    shin = np.linalg.norm(rest[roles[f"{side}_ankle"]] - rest[roles[f"{side}_knee"]])
    scale = shin / np.linalg.norm(target[t[f"{side}_ankle"]] - target[t[f"{side}_knee"]])
    coefficients = [foot @ axis for axis in vectors[0]]
    return tuple(float(v) for v in scale * sum(c * a for c, a in zip(coefficients, vectors[1])))


def _refuse(path: str | Path, what: str) -> MotionInputError:
    return MotionInputError(path, f"unknown skeleton: {what}", kind="unknown_skeleton")


def _complete_named_limbs(sides: list[str | None],
                          parts: list[str]) -> dict[tuple[str, str], bool]:
    """(side, "leg" | "arm") -> whether the joints named for that limb cover it."""
    named: dict[tuple[str, str], set[str]] = {}
    for side, part in zip(sides, parts):
        limb = ("leg" if part in _LEG_PARTS or part == "foot" else
                "arm" if part in _ARM_PARTS or part == "shoulder" else None)
        if side and limb:
            named.setdefault((side, limb), set()).add(part)
    needs = {"leg": ({"hip"}, {"knee"}, {"ankle", "foot"}),
             "arm": ({"upper_arm", "shoulder"}, {"elbow"}, {"wrist"})}
    return {key: all(found & need for need in needs[key[1]]) for key, found in named.items()}


def _away_from(tree: _Tree, pair: _Pair) -> np.ndarray:
    """Rest-pose direction from a pair's joint into the rest of the body: along the path to
    the farthest joint outside the pair (through a child or the parent), a tenth of the
    skeleton's reach out."""
    distance, previous = {pair.node: 0.0}, {}
    queue = [pair.node]
    for j in queue:
        parent = int(tree.parents[j])
        for k, step in [(c, tree.length[c]) for c in tree.children[j]] + (
                [(parent, tree.length[j])] if parent >= 0 else []):
            if k not in distance and k not in pair.chains:
                distance[k], previous[k] = distance[j] + step, j
                queue.append(k)
    route = [max(distance, key=distance.__getitem__)]
    while route[-1] != pair.node:
        route.append(previous[route[-1]])
    point = next((j for j in reversed(route) if distance[j] >= 0.1 * tree.size), route[0])
    return tree.rest[point] - tree.rest[pair.node]


def _pair_kind(tree: _Tree, pair: _Pair, parts: list[str]) -> str:
    """"leg" or "arm": by the names on the pair's chains, else by the rest pose (legs point
    away from the rest of the body; arms, hanging, raised or out, do not)."""
    chain_parts = [parts[j] for c in pair.chains for j in tree.principal(c)]
    legs = sum(p in _LEG_PARTS or p == "foot" for p in chain_parts)
    arms = sum(p in _ARM_PARTS or p == "shoulder" for p in chain_parts)
    if legs != arms:
        return "leg" if legs > arms else "arm"
    ends = np.mean([tree.rest[tree.principal(c)[-1]] for c in pair.chains], axis=0)
    limb, body = ends - tree.rest[pair.node], _away_from(tree, pair)
    cosine = limb @ body / max(np.linalg.norm(limb) * np.linalg.norm(body), 1e-12)
    return "leg" if cosine < -0.5 else "arm"


def _missing_limbs(tree: _Tree, pairs: list[_Pair], sides: list[str | None],
                   parts: list[str]) -> str:
    found = {_pair_kind(tree, max(pairs, key=lambda p: p.reach), parts)} if pairs else set()
    named = _complete_named_limbs(sides, parts)
    missing = []
    for limb, what in (("leg", LEG), ("arm", ARM)):
        if limb in found:
            continue
        lacking = [s for s in ("left", "right") if not named.get((s, limb), False)]
        if len(lacking) == 1 or (lacking and any((s, limb) in named for s in ("left", "right"))):
            missing += [f"no {side} {what}" for side in lacking]
        else:
            missing.append(f"no two mirrored {what.replace(' chain', ' chains')}")
    return "; ".join(missing)


def _head(tree: _Tree, parts: list[str], legs: _Pair, arms: _Pair,
          path: str | Path) -> tuple[int, list[int]]:
    """The head joint and the route to it from the arms' joint: the first joint named head on
    the farthest-reaching other branch, else that branch's second joint (its first when it
    has one)."""
    others = _other_branches(tree, arms.node, arms, legs)
    if not others:
        raise _refuse(path, f"no {HEAD} above '{tree.names[arms.node]}'")
    start = max(others, key=tree.branch)
    named = [j for j in tree.subtree(start) if parts[j] == "head"]
    route = tree.path(arms.node, named[0]) if named else tree.principal(start)
    assert route is not None
    if named:
        return named[0], route
    chain = _chain(tree, arms.node, route, parts)
    heads = [i for i, j in enumerate(chain) if parts[j] != "neck"]
    if not heads:
        raise _refuse(path, f"no head joint: the {HEAD} above '{tree.names[arms.node]}' ends "
                      f"at '{tree.names[route[-1]]}'")
    return chain[next((i for i in heads if i >= 1), heads[0])], route


def _sided_limbs(tree: _Tree, sides: list[str | None], parts: list[str], frames: _Frames,
                 legs: _Pair, arms: _Pair, trunk: dict[str, int],
                 path: str | Path) -> tuple[dict[str, int], str]:
    """The leg and arm roles with their sides (``left_hip``...), and how the sides were told:
    the weakest evidence used, "names" > "geometry" > "file order"."""
    roles: dict[str, int] = {}
    evidence = []
    for pair, kind in ((legs, "leg"), (arms, "arm")):
        chains = [_chain(tree, pair.node, tree.principal(c), parts) for c in pair.chains]
        found = [_arm_roles(tree, chain, parts) if kind == "arm" else _leg_roles(chain, parts)
                 for chain in chains]
        required = ("hip", "knee", "ankle") if kind == "leg" else ("shoulder", "elbow", "wrist")
        first_left, how = _first_is_left_by_names(tree, sides, pair), "names"
        if first_left is None and all(all(r in f for r in required) for f in found):
            first_left, how = (
                _legs_first_is_left(frames, (found[0], found[1]), trunk["pelvis"],
                                    trunk["head"], tree.size) if kind == "leg" else
                _arms_first_is_left(frames, (found[0], found[1]), roles["left_hip"],
                                    roles["right_hip"], tree.size)), "geometry"
        if first_left is None:
            first_left, how = True, "file order"
        evidence.append(how)
        order = (0, 1) if first_left else (1, 0)
        for side, k in zip(("left", "right"), order):
            lacking = [r for r in required if r not in found[k]]
            if lacking:
                raise _refuse(path, f"no {side} {LEG if kind == 'leg' else ARM}: the chain "
                              f"from '{tree.names[pair.chains[k]]}' has no "
                              f"{' or '.join(lacking)}")
            roles |= {f"{side}_{role}": j for role, j in found[k].items()}
    weakest = next(h for h in ("file order", "geometry", "names") if h in evidence)
    return roles, weakest


def map_by_topology(
    skeleton: SourceSkeleton, positions: np.ndarray, path: str | Path
) -> SkeletonMatch:
    """Map a skeleton onto the 22 SMPL joints by its chains (see the module docstring).

    Args:
        skeleton: the file's joints and End Sites.
        positions: (T, N, 3) their positions over the motion (for telling sides apart).
        path: the file, for error messages.

    Raises:
        MotionInputError: (kind "unknown_skeleton") the skeleton lacks a leg, an arm or the
            head; the message says which.
    """
    tree = _Tree(skeleton)
    if not tree.size > 0:
        raise _refuse(path, "degenerate skeleton: no joint branches with bones of non-zero length")
    named = [parse_joint_name(n) for n in skeleton.names[: skeleton.num_joints]]
    sides = [s for s, _ in named]
    parts = [p for _, p in named]
    pairs = _limb_pairs(tree)
    found = _legs_and_arms(tree, pairs)
    if found is None:
        raise _refuse(path, _missing_limbs(tree, pairs, sides, parts))
    legs, arms = found
    head, head_route = _head(tree, parts, legs, arms, path)
    root_route = [0] + (tree.path(0, legs.node) or [])
    pelvis = next((j for j in reversed(root_route) if parts[j] == "pelvis"), legs.node)
    roles = {"pelvis": pelvis, "head": head}
    roles |= _spine_roles(tree, parts, pelvis, arms.node, head_route, head)
    frames = _Frames(skeleton.rest[: skeleton.num_joints], positions[:, : skeleton.num_joints])
    limbs, sides_from = _sided_limbs(tree, sides, parts, frames, legs, arms, roles, path)
    roles |= limbs

    estimated = []
    for side in ("left", "right"):
        if f"{side}_foot" in roles:
            continue
        ankle = roles[f"{side}_ankle"]
        end = tree.end_site.get(ankle)
        if end is not None and (np.linalg.norm(skeleton.rest[end] - skeleton.rest[ankle])
                                > _COINCIDENT * tree.size):
            roles[f"{side}_foot"] = end
        else:
            vector = _estimated_foot(skeleton.rest, roles, side)
            estimated.append((JOINT_INDEX[f"{side}_foot"], ankle, vector))
    source_index = np.full(len(JOINT_INDEX), -1, dtype=np.int64)
    for role, j in roles.items():
        source_index[JOINT_INDEX[role]] = j
    return SkeletonMatch(CONVENTION, source_index, tuple(estimated), sides=sides_from)
