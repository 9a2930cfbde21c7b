"""BackgroundEncoder: another encoder fed from a worker thread, so encoding overlaps with rendering.

llvmpipe renders on the CPU and x264 encodes on it; on two cores the two can run side by side. MuJoCo's
``mjr_render`` and PyAV's encode both release the GIL, so a thread is enough. The queue is short: frames are
large, and a slow encoder should slow the renderer down rather than fill the memory.
"""

from __future__ import annotations

import queue
import threading
import time

import numpy as np

from player.render.encoders.encoder import Encoder

__all__ = ["BackgroundEncoder"]

#: Frames in flight between the renderer and the encoder.
QUEUE_FRAMES = 4
_DONE = None


class BackgroundEncoder(Encoder):
    """Runs ``inner.write`` on a worker thread; :meth:`close` waits for it and finishes ``inner``.

    An error raised by the inner encoder is raised again here, from the next :meth:`write` or from
    :meth:`close`.

    Attributes:
        busy_s: Time the worker spent inside ``inner.write`` (s): the encoding cost, whether it overlapped or not.
    """

    def __init__(self, inner: Encoder, depth: int = QUEUE_FRAMES) -> None:
        self.inner = inner
        self.name = inner.name
        self.path = inner.path
        self.busy_s = 0.0
        self._queue: queue.Queue[np.ndarray | None] = queue.Queue(maxsize=depth)
        self._error: BaseException | None = None
        self._done = False
        self._worker = threading.Thread(target=self._run, name="render-encoder", daemon=True)
        self._worker.start()

    def _run(self) -> None:
        while True:
            frame = self._queue.get()
            if frame is _DONE:
                return
            if self._error is not None:
                continue  # drain: the writer is told at its next call
            started = time.perf_counter()
            try:
                self.inner.write(frame)
            except BaseException as exc:  # handed to the rendering thread, raised there
                self._error = exc
            self.busy_s += time.perf_counter() - started

    def write(self, frame: np.ndarray) -> None:
        """Queue one frame (the renderer must not change it afterwards: it hands over a new array per frame)."""
        self._raise_if_failed()
        self._queue.put(frame)

    def close(self) -> None:
        """Wait for the queued frames, then finish the inner encoder."""
        if self._done:
            return
        self._done = True
        self._queue.put(_DONE)
        self._worker.join()
        if self._error is not None:
            self.inner.abort()
            self._raise_if_failed()
        self.inner.close()

    def abort(self) -> None:
        """Drop what is queued and abort the inner encoder."""
        if self._done:
            return
        self._done = True
        self._error = self._error or RuntimeError("aborted")
        self._queue.put(_DONE)
        self._worker.join()
        self.inner.abort()

    def _raise_if_failed(self) -> None:
        if self._error is not None:
            error, self._error = self._error, RuntimeError("the encoder failed earlier")
            raise error
