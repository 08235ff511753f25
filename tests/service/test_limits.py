"""Capacity: a full queue answers 503 with Retry-After; concurrent registration in one process makes one hand."""

from __future__ import annotations

import threading
from collections.abc import Iterator

import httpx
import pytest
from conftest import Obj, Upload
from servers import Server


@pytest.fixture(scope="module")
def narrow(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    d = tmp_path_factory.mktemp("narrow")
    s = Server({"UNIGRASP_DATA_DIR": str(d / "data"), "UNIGRASP_MAX_CONCURRENCY": "1", "UNIGRASP_MAX_QUEUE": "0"},
               d / "server.log")
    yield s
    s.stop()


def test_full_queue_answers_503_with_retry_after(narrow: Server, uploads: dict[str, Upload],
                                                 objects: dict[str, Obj]) -> None:
    up, o = uploads["allegro-3f"], objects["cylinder"]
    with httpx.Client(base_url=narrow.url, timeout=60) as c:
        r = c.post("/v1/hands", files={"file": (up.filename, up.data)},
                   data={"options": __import__("json").dumps(up.options)})
        hid = r.json()["id"]
        body = {"points": o.points.tolist(), "top_k": 100, "timeout_ms": 2000}
        results: list[httpx.Response] = []
        lock = threading.Lock()
        started = threading.Event()

        def slow() -> None:
            started.set()
            resp = httpx.post(f"{narrow.url}/v1/hands/{hid}/grasps", json=body, timeout=60)
            with lock:
                results.append(resp)

        def in_flight() -> float:
            line = next(x for x in c.get("/metrics").text.splitlines() if x.startswith("unigrasp_requests_in_flight"))
            return float(line.split()[-1])

        t = threading.Thread(target=slow)
        t.start()
        started.wait()
        while in_flight() < 2 and t.is_alive():  # the slow request, and this /metrics one
            pass
        busy = []
        for _ in range(5):  # the slow request holds the only worker for 2 s or more
            r = c.post(f"/v1/hands/{hid}/grasps", json=body)
            busy.append(r)
            if r.status_code == 503:
                break
        t.join()
        refused = [r for r in busy if r.status_code == 503]
        assert refused, [r.status_code for r in busy]
        assert refused[0].headers["retry-after"] == "1"
        assert "over capacity" in refused[0].json()["detail"]
        assert results[0].status_code == 200
        assert c.get("/healthz").status_code == 200  # health never queues behind work
        assert "unigrasp_over_capacity_total" in c.get("/metrics").text


def test_concurrent_registration_in_one_process(narrow: Server, uploads: dict[str, Upload]) -> None:
    up = uploads["proc-2f"]
    statuses: list[int] = []
    lock = threading.Lock()

    def register() -> None:
        r = httpx.post(narrow.url + "/v1/hands", files={"file": (up.filename, up.data)}, timeout=60)
        with lock:
            statuses.append(r.status_code)

    threads = [threading.Thread(target=register) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    # the queue holds none: some may be refused, and of those served exactly one created the hand
    assert statuses.count(201) == 1 and set(statuses) <= {200, 201, 503}, statuses


def test_the_limiter_says_a_request_is_alone_only_while_no_other_runs() -> None:
    """WorkLimiter.alone, asked from inside the work it runs: True for one job, False while two overlap."""
    import anyio

    from service.limits import WorkLimiter

    limiter = WorkLimiter(2, 4)
    both_in = threading.Barrier(2, timeout=10)
    seen: list[bool] = []

    def lone() -> bool:
        return limiter.alone()

    def paired() -> None:
        both_in.wait()  # the two jobs run at once here
        seen.append(limiter.alone())
        both_in.wait()

    async def main() -> None:
        assert await limiter.run(lone)
        async with anyio.create_task_group() as tg:
            tg.start_soon(limiter.run, paired)
            tg.start_soon(limiter.run, paired)
        assert limiter.alone()

    anyio.run(main)
    assert seen == [False, False]
