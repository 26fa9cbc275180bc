"""Label-free segmentation of sitting takes against the synthesizer's true phases."""

from __future__ import annotations

import json
from collections import Counter

import numpy as np
import pytest

from motion.errors import MotionInputError
from motion.formats.bvh import write_bvh
from motion.synth import synthesize_locomotion, synthesize_sitting_take
from sampaug.segment import (
    SEGMENT_TYPES, NoSittingError, Phase, SegmentConfig, cut_segments, detect_phases,
    read_phase_labels, seated_events,
)
from sampaug.takes import read_take

TOLERANCE = 5  # frames: 0.25 s at 20 fps
TRANSITIONS = ("sitting_down", "seated", "standing_up")


def _true(sidecar: dict) -> list[tuple[str, int, int]]:
    return [(p["name"], p["start_frame"], p["end_frame"]) for p in sidecar["phases"]
            if p["name"] in TRANSITIONS]


def _assert_matches(detected: list[Phase], truth: list[tuple[str, int, int]]) -> None:
    found = [(p.name, p.start, p.end) for p in detected if p.name in TRANSITIONS]
    assert [f[0] for f in found] == [t[0] for t in truth]
    errors = np.abs(np.array([f[1:] for f in found]) - np.array([t[1:] for t in truth]))
    assert errors.max() <= TOLERANCE, (found, truth)


def _assert_covers(phases: list[Phase], num_frames: int) -> None:
    assert phases[0].start == 0 and phases[-1].end == num_frames
    assert all(a.end == b.start and a.name != b.name for a, b in zip(phases, phases[1:]))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_detected_boundaries_are_within_a_quarter_second(seed):
    for take_id in ("sit000", "sit001", "sit002"):
        take = synthesize_sitting_take(take_id, seed)
        phases = detect_phases(take.joints)
        _assert_covers(phases, len(take.joints))
        _assert_matches(phases, _true(take.sidecar))


def test_detection_survives_the_bvh_round_trip(tmp_path):
    take = synthesize_sitting_take("sit003", 4)
    path = tmp_path / "sit003.bvh"
    write_bvh(path, take.local_rotations, take.root_positions, 20.0)
    _assert_matches(detect_phases(read_take(path).joints), _true(take.sidecar))


def test_a_take_without_sitting_is_rejected_with_a_reason():
    walk = synthesize_locomotion("000001", 0).joints
    phases = detect_phases(walk)
    assert [p.name for p in phases] == ["walking"]
    with pytest.raises(NoSittingError, match="no seated phase") as error:
        cut_segments("000001", phases, SegmentConfig(), 0)
    assert error.value.kind == "no_sitting"


def test_a_take_cut_before_its_first_sit_is_rejected():
    take = synthesize_sitting_take("sit000", 0)
    first_sit = next(p["start_frame"] for p in take.sidecar["phases"] if p["name"] == "sitting_down")
    phases = detect_phases(take.joints[: first_sit + 5])
    with pytest.raises(NoSittingError):
        cut_segments("sit000", phases, SegmentConfig(), 0)


def test_a_take_starting_seated_begins_with_the_seated_phase():
    take = synthesize_sitting_take("sit000", 0)
    seated = next(p for p in take.sidecar["phases"] if p["name"] == "seated")
    phases = detect_phases(take.joints[seated["start_frame"] + 20 :])
    assert phases[0].name == "seated" and phases[1].name == "standing_up"


def test_segments_are_valid_deterministic_and_about_per_take():
    take = synthesize_sitting_take("sit001", 0)
    phases = detect_phases(take.joints)
    config = SegmentConfig()
    segments = cut_segments("sit001", phases, config, seed=7)
    assert abs(len(segments) - config.per_take) <= 2
    assert len({s.segment_id for s in segments}) == len(segments)
    assert len({(s.start, s.end, s.segment_type) for s in segments}) == len(segments)
    events = seated_events(phases)
    seated = np.zeros(len(take.joints), dtype=bool)
    for e in events:
        seated[e.start : e.end] = True
    for s in segments:
        assert s.segment_type in SEGMENT_TYPES
        assert config.min_frames <= s.num_frames <= config.max_frames
        np.testing.assert_array_equal(s.seated_frames, np.flatnonzero(seated[s.start : s.end]) + s.start)
        first, last = seated[s.start], seated[s.end - 1]
        assert (first, last) == {"walk_then_sit": (False, True), "stand_up_then_sit": (True, True),
                                 "stand_up_from_sitting": (True, False),
                                 "walk_from_sitting": (True, False)}[s.segment_type]
        assert all(events[i].start < s.end and s.start < events[i].end for i in s.events)
    counts = Counter(s.segment_type for s in segments)
    assert set(counts) >= {"walk_then_sit", "stand_up_from_sitting", "walk_from_sitting"}
    again = cut_segments("sit001", phases, config, seed=7)
    assert [(s.segment_id, s.start, s.end) for s in again] == [(s.segment_id, s.start, s.end) for s in segments]
    other = cut_segments("sit001", phases, config, seed=8)
    assert [(s.start, s.end) for s in other] != [(s.start, s.end) for s in segments]


def test_stand_up_then_sit_needs_two_seats_within_max_frames():
    phases = [Phase("seated", 0, 60), Phase("standing_up", 60, 90), Phase("walking", 90, 100),
              Phase("sitting_down", 100, 130), Phase("seated", 130, 200)]
    segments = cut_segments("t", phases, SegmentConfig(per_take=40), 0)
    both = [s for s in segments if s.segment_type == "stand_up_then_sit"]
    assert both and all(s.events == (0, 1) for s in both)
    far = [Phase("seated", 0, 60), Phase("standing_up", 60, 90), Phase("walking", 90, 300),
           Phase("sitting_down", 300, 330), Phase("seated", 330, 400)]
    assert not any(s.segment_type == "stand_up_then_sit"
                   for s in cut_segments("t", far, SegmentConfig(per_take=40), 0))


def test_label_file_overrides_detection_and_accepts_the_sidecar(tmp_path):
    take = synthesize_sitting_take("sit002", 1)
    path = tmp_path / "sit002.json"
    path.write_text(json.dumps(take.sidecar))
    labels = read_phase_labels(path, len(take.joints))
    _assert_covers(labels, len(take.joints))
    assert [(p.name, p.start, p.end) for p in labels if p.name in TRANSITIONS] == _true(take.sidecar)
    assert "turning" not in {p.name for p in labels}


@pytest.mark.parametrize(("content", "reason"), [
    ("{", "cannot read"),
    ('{"phases": [{"name": "walking", "start_frame": 0}]}', "needs name"),
    ('{"phases": [{"name": "jumping", "start_frame": 0, "end_frame": 10}]}', "unknown name"),
    ('{"phases": [{"name": "walking", "start_frame": 0, "end_frame": 5},'
     ' {"name": "seated", "start_frame": 6, "end_frame": 10}]}', "do not follow"),
    ('{"phases": [{"name": "walking", "start_frame": 0, "end_frame": 8}]}', "cover 8 frames"),
])
def test_bad_label_files_name_the_file_and_reason(tmp_path, content, reason):
    path = tmp_path / "labels.json"
    path.write_text(content)
    with pytest.raises(MotionInputError, match=reason) as error:
        read_phase_labels(path, 10)
    assert str(path) in str(error.value) and error.value.kind == "bad_labels"
