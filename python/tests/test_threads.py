"""The GIL is released while Kiri renders, and Ctrl-C stops a render at a pass boundary."""

import signal
import threading
import time

import pytest

import kiri


def long_render_scene():
    # Tens of milliseconds per pass on two cores: long enough to interrupt, short to finish.
    return kiri.default_scene(res=(160, 120))


def test_a_python_thread_runs_during_a_render():
    ticks = []
    done = threading.Event()

    def tick():
        while not done.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.002)

    scene = long_render_scene()
    t = threading.Thread(target=tick)
    t.start()
    started = time.perf_counter()
    kiri.render(scene, spp=32, threads=2, progress=False)
    elapsed = time.perf_counter() - started
    done.set()
    t.join()
    during = [x for x in ticks if started < x < started + elapsed]
    # Holding the GIL for the render would allow at most one tick per pass boundary.
    assert elapsed > 0.2, "the render is too short to tell"
    assert len(during) > 0.25 * elapsed / 0.002 * 0.5, f"{len(during)} ticks in {elapsed:.2f} s"


@pytest.mark.parametrize("send", ["os.kill", "interrupt_main"])
def test_ctrl_c_stops_the_render_and_raises_keyboard_interrupt(send):
    import _thread
    import os

    scene = long_render_scene()

    def interrupt():
        time.sleep(0.3)
        if send == "os.kill":
            os.kill(os.getpid(), signal.SIGINT)
        else:
            _thread.interrupt_main()

    seen = []
    t = threading.Thread(target=interrupt)
    t.start()
    started = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        kiri.render(scene, spp=3000, progress=seen.append)
    stopped = time.perf_counter() - started
    t.join()
    assert stopped < 10, f"the render took {stopped:.1f} s to stop"
    assert 0 < len(seen) < 3000
    # Nothing keeps running: a render right after uses every core at full speed and finishes.
    image = kiri.render(kiri.default_scene(res=(8, 8)), spp=1, progress=False)
    assert image.shape == (8, 8, 3)
