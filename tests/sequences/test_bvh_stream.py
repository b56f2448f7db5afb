"""BVH line protocol: round trip of header and frames, and sender -> receiver on loopback."""

from __future__ import annotations

import threading
from pathlib import Path

import numpy as np
import pytest

from pose2robot.errors import InvalidInput
from pose2robot.sequences.bvh import load_bvh
from pose2robot.sequences.bvh_protocol import (
    FrameLine,
    encode_end,
    encode_frame,
    encode_header,
    hierarchy_text,
    parse_line,
    read_header,
)
from pose2robot.sequences.bvh_stream import BvhSkeletonizer, BvhStreamSource, send_bvh

WALK = Path(__file__).parents[1] / "data" / "bandai_style_walk.bvh"


def test_protocol_round_trip() -> None:
    skeleton, motion, frame_time = load_bvh(WALK)
    text = encode_header(hierarchy_text(WALK.read_text().splitlines(keepends=True)), len(motion), frame_time)
    lines = text.splitlines(keepends=True) + [encode_frame(k, row) for k, row in enumerate(motion)]
    lines.append(encode_end(len(motion)))
    header, reader = read_header(iter(lines))
    assert header.skeleton.names == skeleton.names and header.n_frames == len(motion)
    assert header.frame_time_s == pytest.approx(frame_time)
    parsed = [parse_line(line, skeleton.n_channels, 0) for line in reader.rest()]
    assert parsed[-1] == len(motion)
    frames = [p for p in parsed[:-1] if isinstance(p, FrameLine)]
    assert [f.seq for f in frames] == list(range(len(motion)))
    assert np.array_equal(np.stack([f.values for f in frames]), motion)  # repr floats round-trip exactly


def test_plain_bvh_lines_and_bad_lines() -> None:
    plain = parse_line("1 2 3", 3, 7)
    assert isinstance(plain, FrameLine) and plain.seq is None and plain.values.tolist() == [1, 2, 3]
    with pytest.raises(InvalidInput, match="line 7"):
        parse_line("1 2", 3, 7)
    with pytest.raises(InvalidInput, match="finite"):
        parse_line("1 nan 3", 3, 7)
    with pytest.raises(InvalidInput, match="END"):
        parse_line("END x", 3, 7)


def test_sender_and_receiver_on_loopback() -> None:
    skeleton, motion, _ = load_bvh(WALK)
    with BvhStreamSource("127.0.0.1", 0, accept_timeout_s=10) as source:
        reports = []
        sender = threading.Thread(target=lambda: reports.append(send_bvh(WALK, "127.0.0.1", source.port, rate_hz=400)))
        sender.start()
        frames = list(source)
        sender.join(timeout=10)
    assert reports and reports[0].sent == len(motion)
    assert source.stats.received == len(motion) and source.stats.lost == 0 and source.stats.announced == len(motion)
    assert [f.index for f in frames] == list(range(len(motion)))
    expected = BvhSkeletonizer(skeleton, motion[0])
    for k in (0, len(motion) // 2, len(motion) - 1):
        assert np.allclose(frames[k].p_m, expected(motion[k]), atol=1e-12)


def test_receiver_counts_a_gap() -> None:
    skeleton, motion, frame_time = load_bvh(WALK)
    text = encode_header(hierarchy_text(WALK.read_text().splitlines(keepends=True)), 3, frame_time)
    lines = text.splitlines(keepends=True) + [encode_frame(0, motion[0]), encode_frame(2, motion[1]), encode_end(4)]
    source = BvhStreamSource("127.0.0.1", 0)
    try:
        header, reader = read_header(iter(lines))
        source.frame_time_s = header.frame_time_s
        frames = list(source._frames(header.skeleton, reader))
    finally:
        source.close()
    assert [f.index for f in frames] == [0, 2]
    assert source.stats.lost == 2  # frame 1 and frame 3 (announced by END 4, never sent)
