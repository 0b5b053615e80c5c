"""VideoReader: frame-exact random access, counts, truncated and unreadable files.

The oracle: every test video carries its own frame number, drawn as a 10-bit code of big
black/white blocks that survive compression, so any frame can be identified by content.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import av
import cv2
import numpy as np
import pytest

from surgpath.errors import SurgpathInputError
from surgpath.tracking import video as video_mod
from surgpath.tracking.video import FrameIndexError, VideoReader

W, H = 192, 144
N = 150
FPS = 25


def coded_frame(i: int) -> np.ndarray:
    """A frame whose content encodes ``i`` (bits as blocks) plus a moving gradient."""
    f = np.empty((H, W, 3), np.uint8)
    f[:] = np.linspace(30, 90, W, dtype=np.uint8)[None, :, None]
    f[:, :, 2] = (i * 7) % 200  # frame-wise varying colour, so frames differ everywhere
    for b in range(10):
        r, c = divmod(b, 5)
        if (i >> b) & 1:
            f[10 + r * 64 : 10 + r * 64 + 52, 4 + c * 38 : 4 + c * 38 + 32] = 235
        else:
            f[10 + r * 64 : 10 + r * 64 + 52, 4 + c * 38 : 4 + c * 38 + 32] = 15
    return f


def frame_code(f: np.ndarray) -> int:
    """Read the frame number back from a decoded frame."""
    v = 0
    for b in range(10):
        r, c = divmod(b, 5)
        if f[10 + r * 64 + 26, 4 + c * 38 + 16].mean() > 125:
            v |= 1 << b
    return v


def write_h264(path: Path, n: int = N, faststart: bool = False) -> Path:
    """An H.264 MP4 with B-frames and a short GOP (seeks land on keyframes)."""
    opts = {"movflags": "faststart"} if faststart else {}
    with av.open(str(path), "w", format="mp4", options=opts) as c:
        s = c.add_stream("libx264", rate=FPS)
        s.width, s.height, s.pix_fmt = W, H, "yuv420p"
        s.options = {"crf": "20", "preset": "veryfast", "g": "24", "bf": "3"}
        for i in range(n):
            frame = av.VideoFrame.from_ndarray(coded_frame(i), format="bgr24")
            for p in s.encode(frame):
                c.mux(p)
        for p in s.encode():
            c.mux(p)
    return path


def write_mjpg_avi(path: Path, n: int = 80) -> Path:
    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), FPS, (W, H))
    for i in range(n):
        w.write(coded_frame(i))
    w.release()
    return path


@pytest.fixture(scope="module")
def mp4(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_h264(tmp_path_factory.mktemp("video") / "coded.mp4")


@pytest.fixture(scope="module")
def sequential(mp4: Path) -> list[np.ndarray]:
    """Every frame by a plain sequential decode (OpenCV, no seeking)."""
    cap = cv2.VideoCapture(str(mp4), cv2.CAP_FFMPEG)
    out = []
    while True:
        ok, f = cap.read()
        if not ok:
            break
        out.append(f)
    cap.release()
    return out


def test_sequential_frames_fps_and_count(mp4: Path, sequential: list[np.ndarray]) -> None:
    assert len(sequential) == N
    with VideoReader(mp4) as v:
        assert (v.width, v.height) == (W, H)
        assert v.fps == pytest.approx(FPS)
        assert v.frame_count == N == len(v)
        assert v.duration == pytest.approx(N / FPS)
        assert not v.truncated
        assert v.codec.lower() in {"h264", "avc1"}
        got = [(i, frame_code(f)) for i, f in v.frames()]
    assert got == [(i, i) for i in range(N)]


def test_random_access_is_frame_exact(mp4: Path, sequential: list[np.ndarray]) -> None:
    rng = np.random.default_rng(0)
    with VideoReader(mp4, cache_size=4) as v:
        # k + 50 then k (a jump back beyond the cache), then random jumps both ways
        order = []
        for k in (0, 13, 37, 60, 99):
            order += [k + 50, k]
        order += [*list(rng.integers(0, N, 40)), N - 1, 0, N - 1]
        for k in order:
            f = v.read(int(k))
            assert frame_code(f) == k
            assert np.array_equal(f, sequential[int(k)]), f"frame {k} differs from decode"
        assert v.seeks > 0  # the long jumps really did seek


def test_cache_lru_and_copies(mp4: Path) -> None:
    with VideoReader(mp4, cache_size=3) as v:
        a = v.read(5)
        a[:] = 0  # the caller may draw on it: the cache must not change
        assert frame_code(v.read(5)) == 5 and v.read(5).any()
        for k in (6, 7, 8):
            v.read(k)
        assert v.cached_indices() == [6, 7, 8]
        v.read(6)  # a hit moves it to the most recent end
        assert v.cached_indices() == [7, 8, 6]


def test_frames_interleaved_with_reads(mp4: Path) -> None:
    with VideoReader(mp4) as v:
        it = v.frames(20, 30)
        seen = []
        for i, f in it:
            seen.append((i, frame_code(f)))
            if i == 24:
                assert frame_code(v.read(120)) == 120  # moves the decoder elsewhere
        assert seen == [(i, i) for i in range(20, 30)]
        assert [i for i, _ in v.frames(N - 2, N + 10)] == [N - 2, N - 1]


class _WrongSeekCapture:
    """A capture whose seeks land 5 frames early (but which reports where it is)."""

    def __init__(self, cap: cv2.VideoCapture) -> None:
        self._cap = cap

    def set(self, prop: int, value: float) -> bool:
        if prop == cv2.CAP_PROP_POS_FRAMES:
            value = max(0.0, value - 5)
        return self._cap.set(prop, value)

    def __getattr__(self, name: str):
        return getattr(self._cap, name)


class _LyingPositionCapture(_WrongSeekCapture):
    """A capture that lands wrongly and whose reported position means nothing."""

    def get(self, prop: int) -> float:
        if prop == cv2.CAP_PROP_POS_FRAMES:
            return 0.0
        return self._cap.get(prop)


@pytest.mark.parametrize("proxy", [_WrongSeekCapture, _LyingPositionCapture])
def test_bad_seeks_are_caught(mp4: Path, monkeypatch: pytest.MonkeyPatch, proxy) -> None:
    real_open = video_mod._open_capture
    monkeypatch.setattr(video_mod, "_open_capture", lambda path: proxy(real_open(path)))
    with VideoReader(mp4, cache_size=2) as v:
        assert v.frame_count == N
        assert v.positions_reliable is (proxy is _WrongSeekCapture)
        for k in (100, 40, 130, 7, 90):
            assert frame_code(v.read(k)) == k
        assert v.fallbacks > 0


def test_truncated_mp4_is_detected(tmp_path: Path) -> None:
    full = write_h264(tmp_path / "full.mp4", faststart=True)  # index first: survives a cut
    data = full.read_bytes()
    cut = tmp_path / "cut.mp4"
    cut.write_bytes(data[: len(data) * 6 // 10])
    with pytest.raises(SurgpathInputError, match=r"truncated.*declares 150 frames") as err:
        VideoReader(cut)
    assert "\n" not in str(err.value) and "cut.mp4" in str(err.value)
    with VideoReader(cut, allow_truncated=True) as v:
        assert v.truncated and v.declared_frame_count == N
        assert 0.4 * N < v.frame_count < 0.75 * N
        codes = [frame_code(f) for _, f in v.frames()]
        assert codes == list(range(v.frame_count))
        assert frame_code(v.read(v.frame_count - 1)) == v.frame_count - 1
        with pytest.raises(FrameIndexError):
            v.read(v.frame_count)


def test_truncated_avi_is_detected(tmp_path: Path) -> None:
    full = write_mjpg_avi(tmp_path / "full.avi", n=80)
    data = full.read_bytes()
    cut = tmp_path / "cut.avi"
    cut.write_bytes(data[: len(data) // 2])
    with VideoReader(full) as v:
        assert v.frame_count == 80
        assert frame_code(v.read(79)) == 79
    with pytest.raises(SurgpathInputError, match="truncated"):
        VideoReader(cut)
    with VideoReader(cut, allow_truncated=True) as v:
        assert 30 < v.frame_count < 50
        assert [frame_code(f) for _, f in v.frames()] == list(range(v.frame_count))


def test_unreadable_files(tmp_path: Path, mp4: Path) -> None:
    text = tmp_path / "notes.mp4"
    text.write_text("this is not a video\n" * 50)
    empty = tmp_path / "empty.mp4"
    empty.write_bytes(b"")
    lost_index = tmp_path / "lost_index.mp4"  # moov atom at the end, cut off
    lost_index.write_bytes(mp4.read_bytes()[: mp4.stat().st_size // 2])
    cases = {
        tmp_path / "missing.mp4": "no such video file",
        empty: "empty file",
        text: "not a readable video",
        lost_index: "not a readable video",
        tmp_path: "not a file",
    }
    for path, message in cases.items():
        with pytest.raises(SurgpathInputError, match=message) as err:
            VideoReader(path)
        assert "\n" not in str(err.value)
        assert str(path) in str(err.value)


def test_index_errors_and_hash(mp4: Path) -> None:
    with VideoReader(mp4) as v:
        for bad in (-1, N, N + 100):
            with pytest.raises(FrameIndexError, match="out of range"):
                v.read(bad)
        with pytest.raises(IndexError):
            v.read(N)
        with pytest.raises(TypeError):
            v.read(1.5)  # type: ignore[arg-type]
        assert v.sha256 == hashlib.sha256(mp4.read_bytes()).hexdigest()
    v.close()  # idempotent
    with pytest.raises(SurgpathInputError, match="closed"):
        v.read(0)
