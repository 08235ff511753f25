"""Prometheus metrics (API.md ``/metrics``): requests and latency per route and status, requests in
flight, hands registered, the prepared-hand (embedding) cache, IK candidates and successes."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from prometheus_client import CollectorRegistry, Counter, Gauge, Histogram, disable_created_metrics

disable_created_metrics()  # the *_created series double the output and say nothing a scraper needs

#: Latency buckets (s): from a cached GET to a grasp request that spends its whole budget.
BUCKETS = (0.005, 0.01, 0.025, 0.05, 0.1, 0.15, 0.25, 0.4, 0.6, 1.0, 2.0, 5.0, 10.0, 30.0)


class Metrics:
    """One registry per app, so that several apps in one process (tests) do not share counters."""

    def __init__(self) -> None:
        r = self.registry = CollectorRegistry()
        self.requests = Counter("unigrasp_requests_total", "HTTP requests", ["route", "method", "status"], registry=r)
        self.latency = Histogram("unigrasp_request_seconds", "HTTP request latency", ["route", "method"],
                                 buckets=BUCKETS, registry=r)
        self.in_flight = Gauge("unigrasp_requests_in_flight", "HTTP requests being served", registry=r)
        self.hands = Gauge("unigrasp_hands_registered", "hands in the store (all tenants)", registry=r)
        self.cache_hits = Counter("unigrasp_embedding_cache_hits_total",
                                  "grasp requests whose prepared hand (embedding) was in memory", registry=r)
        self.cache_misses = Counter("unigrasp_embedding_cache_misses_total",
                                    "grasp requests that rebuilt the prepared hand from the store", registry=r)
        self.ik_candidates = Counter("unigrasp_ik_candidates_total", "contact sets sent to IK", registry=r)
        self.ik_successes = Counter("unigrasp_ik_successes_total", "contact sets IK solved", registry=r)
        self.valid = Counter("unigrasp_grasps_returned_total", "IK-verified grasps returned", registry=r)
        self.rejected = Counter("unigrasp_over_capacity_total", "requests answered 503 for a full queue", registry=r)

    def count_hands(self, fn: Callable[[], int]) -> None:
        self.hands.set_function(lambda: float(fn()))


class MetricsMiddleware:
    """ASGI middleware: count and time every HTTP request by route template and status."""

    def __init__(self, app: Any, metrics: Metrics) -> None:
        self.app, self.m = app, metrics

    async def __call__(self, scope: dict[str, Any], receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        status = 500
        t0 = time.perf_counter()

        async def send_wrapper(msg: dict[str, Any]) -> None:
            nonlocal status
            if msg["type"] == "http.response.start":
                status = int(msg["status"])
            await send(msg)

        self.m.in_flight.inc()
        try:
            await self.app(scope, receive, send_wrapper)
        finally:
            self.m.in_flight.dec()
            route = scope.get("route")
            path = getattr(route, "path", None) or "unmatched"
            self.m.requests.labels(path, scope["method"], str(status)).inc()
            self.m.latency.labels(path, scope["method"]).observe(time.perf_counter() - t0)
