"""Style detection against the synthesizer's styles; captions deterministic and mirror-safe."""

from __future__ import annotations

import numpy as np
import pytest

from motion.errors import MotionInputError
from motion.mirror import mirror_caption, mirror_joints
from motion.synth import synthesize_sitting_take
from sampaug.captions import SegmentStyle, detect_style, read_annotations, segment_captions
from sampaug.segment import Segment, SegmentConfig, cut_segments, detect_phases

BLEND = 16  # frames the synthesizer blends between styles


def _style_windows(take) -> list[tuple[str, str, Segment]]:
    """(true style, true crossed leg, a segment over the middle of that style) per style range."""
    seated = [p for p in take.sidecar["phases"] if p["name"] == "seated"]
    out = []
    for style in take.sidecar["styles"]:
        a, b = style["start_frame"] + BLEND, style["end_frame"] - BLEND
        cycle = next(k for k, p in enumerate(seated) if p["start_frame"] <= style["start_frame"] < p["end_frame"])
        segment = Segment("w", "t", "stand_up_from_sitting", a, b, (cycle,), np.arange(a, b))
        out.append((style["style"], take.sidecar["crossed_leg"][cycle], segment))
    return out


def test_styles_agree_with_the_synthesizer():
    agree = total = 0
    for seed in (0, 1):
        for take_id in ("sit000", "sit001", "sit002", "sit003"):
            take = synthesize_sitting_take(take_id, seed)
            for truth, leg, segment in _style_windows(take):
                style = detect_style(take.joints, segment, [])
                allowed = {truth, "hands_on_lap"} if truth == "legs_crossed" else {truth}
                agree += truth in style.styles and set(style.styles) <= allowed
                total += 1
                if truth == "legs_crossed":
                    assert style.crossed_leg == leg
    assert total >= 15 and agree / total >= 0.95, (agree, total)


def _take_segments(seed: int = 0):
    take = synthesize_sitting_take("sit001", seed)
    phases = detect_phases(take.joints)
    return take, phases, cut_segments("sit001", phases, SegmentConfig(per_take=30), seed)


def test_mirrored_joints_give_mirrored_sides():
    take, phases, segments = _take_segments()
    mirrored = mirror_joints(take.joints)
    sides = 0
    for segment in segments:
        style, flipped = detect_style(take.joints, segment, phases), detect_style(mirrored, segment, phases)
        swap = {"left": "right", "right": "left"}
        assert flipped.approach_side == swap.get(style.approach_side, style.approach_side)
        assert flipped.crossed_leg == swap.get(style.crossed_leg, style.crossed_leg)
        assert flipped.styles == style.styles
        sides += style.approach_side in ("left", "right")
    assert sides > 0


def test_captions_are_deterministic_varied_and_mirror_safe():
    take, phases, segments = _take_segments()
    for segment in segments:
        style = detect_style(take.joints, segment, phases)
        captions = segment_captions(segment, style, seed=3)
        assert len(captions) == 3 and len(set(captions)) == 3
        assert captions == segment_captions(segment, style, seed=3)
        mirrored = SegmentStyle(style.styles, _swap(style.crossed_leg), _swap(style.approach_side), style.speed)
        assert segment_captions(segment, mirrored, seed=3) == [mirror_caption(c) for c in captions]


def _swap(side: str | None) -> str | None:
    return {"left": "right", "right": "left"}.get(side, side)


def test_captions_name_type_style_and_sides():
    segment = Segment("t_walk_then_sit_0000", "t", "walk_then_sit", 0, 60, (0,), np.arange(40, 60))
    style = SegmentStyle(("arms_crossed", "legs_crossed"), "right", "left", "slowly")
    for caption in segment_captions(segment, style, seed=0, count=4):
        assert "from the left" in caption and "slowly" in caption and "arms" in caption
        assert "right leg" in caption
    plain = segment_captions(segment, SegmentStyle(()), seed=0)
    assert not any(word in c for c in plain for word in ("left", "right", "front"))


def test_annotation_files_json_and_csv(tmp_path):
    js = tmp_path / "notes.json"
    js.write_text('{"sit000_walk_then_sit_0001": ["a person sits", "someone sits down"]}')
    assert read_annotations(js) == {"sit000_walk_then_sit_0001": ["a person sits", "someone sits down"]}
    table = tmp_path / "notes.csv"
    table.write_text('segment_id,caption\ns1,"a person stands up, slowly"\ns1,gets up\ns2,sits\n')
    assert read_annotations(table) == {"s1": ["a person stands up, slowly", "gets up"], "s2": ["sits"]}


@pytest.mark.parametrize(("name", "content", "reason"), [
    ("a.json", "[1, 2]", "mapping segment ids"),
    ("a.json", "{oops", "not JSON"),
    ("a.csv", "id,text\nx,y\n", "header"),
    ("a.csv", "segment_id,caption\nx\n", "2 columns"),
    ("a.json", '{"x": [""]}', "empty"),
])
def test_bad_annotation_files_name_the_file(tmp_path, name, content, reason):
    path = tmp_path / name
    path.write_text(content)
    with pytest.raises(MotionInputError, match=reason) as error:
        read_annotations(path)
    assert str(path) in str(error.value) and error.value.kind == "bad_annotations"
