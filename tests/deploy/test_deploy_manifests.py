"""The deployment files agree with the app: probes on real routes, only settings that exist, threads that
match the CPU limit, replicas that share Redis, a graceful stop longer than uvicorn's. Fast: no Docker,
no cluster, no server (docker/check.sh is the slow proof of the image itself)."""

from __future__ import annotations

import re
from typing import Any

import pytest
from deploy_files import (
    DOCKER,
    PREFIX,
    ROOT,
    ceil_cpus,
    compose,
    cpu_quantity,
    env_of,
    exec_form,
    healthcheck,
    k8s_objects,
    routes,
    serves,
    setting_names,
    stages,
    yaml_docs,
)

THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMBA_NUM_THREADS")
UVICORN_GRACE_S = 30  # unigrasp serve: uvicorn's timeout_graceful_shutdown


def _container() -> dict[str, Any]:
    [c] = k8s_objects()["Deployment"]["spec"]["template"]["spec"]["containers"]
    return c


def _duration_s(text: str) -> float:
    """A compose/Docker duration: "40s", "1m30s", "90s"."""
    units = {"h": 3600, "m": 60, "s": 1, "ms": 0.001}
    parts = re.findall(r"(\d+(?:\.\d+)?)(ms|h|m|s)", text)
    assert parts and "".join(n + u for n, u in parts) == text, text
    return sum(float(n) * units[u] for n, u in parts)


# ---- the app's routes and settings, as the tests read them ---------------------------------------------------

def test_the_app_serves_the_probe_routes() -> None:
    assert {"/healthz", "/readyz", "/metrics"} <= routes()
    assert all(serves(p) for p in ("/healthz", "/readyz", "/metrics"))
    assert not serves("/no-such-route")


# ---- Kubernetes -----------------------------------------------------------------------------------------------

def test_k8s_has_the_objects_and_the_kustomization_lists_every_file() -> None:
    objs = k8s_objects()
    assert set(objs) == {"Deployment", "Service", "ConfigMap", "HorizontalPodAutoscaler"}
    [kust] = yaml_docs(DOCKER / "k8s" / "kustomization.yaml")
    assert sorted(kust["resources"]) == sorted(p.name for p in (DOCKER / "k8s").glob("*.yaml")
                                               if p.name != "kustomization.yaml")


def test_probes_point_at_real_routes_on_the_container_port() -> None:
    c = _container()
    ports = {p["name"]: p["containerPort"] for p in c["ports"]}
    expected = {"livenessProbe": "/healthz", "readinessProbe": "/readyz", "startupProbe": "/healthz"}
    for probe, path in expected.items():
        get = c[probe]["httpGet"]
        assert get["path"] == path, probe
        assert get["path"] in routes() and serves(get["path"]), f"{probe} {get['path']} is not a route of service.app"
        assert get["port"] in ports or get["port"] in ports.values(), probe
    # the start (warm-up grasp; a cold numba cache compiles for ~30 s) gets minutes, not the liveness budget
    startup = c["startupProbe"]
    assert startup["periodSeconds"] * startup["failureThreshold"] >= 120
    assert ports["http"] == 8000


def test_every_unigrasp_variable_exists_in_the_settings() -> None:
    objs = k8s_objects()
    used = set(objs["ConfigMap"]["data"]) | {e["name"] for e in _container()["env"]}
    for svc in compose()["services"].values():
        used |= set(svc.get("environment", {}))
    used |= set(env_of([i for stage in stages() for i in stage]))
    unigrasp = {v for v in used if v.startswith(PREFIX)}
    assert unigrasp, "no UNIGRASP_ variables found"
    assert unigrasp <= setting_names(), f"not settings of service.config.Settings: {unigrasp - setting_names()}"
    assert all(isinstance(v, str) for v in objs["ConfigMap"]["data"].values()), "ConfigMap values must be strings"


def test_configmap_values_are_valid_settings(monkeypatch: pytest.MonkeyPatch) -> None:
    from service.config import Settings

    for k, v in k8s_objects()["ConfigMap"]["data"].items():
        monkeypatch.setenv(k, v)
    s = Settings()
    assert s.redis_url, "several pods cannot share one SQLite file: the ConfigMap must set UNIGRASP_REDIS_URL"


def test_threads_match_the_cpu_limit() -> None:
    c = _container()
    limits, requests = c["resources"]["limits"], c["resources"]["requests"]
    assert {"cpu", "memory"} <= set(limits) and {"cpu", "memory"} <= set(requests)
    assert cpu_quantity(requests["cpu"]) <= cpu_quantity(limits["cpu"])
    env = {e["name"]: e for e in c["env"]}
    conc = env["UNIGRASP_MAX_CONCURRENCY"]
    if "valueFrom" in conc:  # the limit itself, rounded up: it cannot drift from it
        ref = conc["valueFrom"]["resourceFieldRef"]
        assert ref["resource"] == "limits.cpu" and str(ref.get("divisor", "1")) == "1"
        assert ref.get("containerName", c["name"]) == c["name"]
        workers = ceil_cpus(limits["cpu"])
    else:
        workers = int(conc["value"])
    assert workers == ceil_cpus(limits["cpu"])
    for var in THREAD_VARS:
        assert var in env, f"{var} is not set: a library would start one thread per node CPU"
        assert workers * int(env[var]["value"]) <= ceil_cpus(limits["cpu"]), var


def test_compose_threads_match_its_cpu_limit() -> None:
    for name, svc in compose()["services"].items():
        if not name.startswith("unigrasp"):
            continue
        env, cpus = svc["environment"], ceil_cpus(svc["deploy"]["resources"]["limits"]["cpus"])
        assert int(env["UNIGRASP_MAX_CONCURRENCY"]) == cpus, name
        for var in THREAD_VARS:
            assert int(env["UNIGRASP_MAX_CONCURRENCY"]) * int(env[var]) <= cpus, (name, var)


def test_graceful_stop_outlasts_uvicorns() -> None:
    pod = k8s_objects()["Deployment"]["spec"]["template"]["spec"]
    pre_stop = _container()["lifecycle"]["preStop"]["exec"]["command"]
    assert pre_stop[0] == "sleep"
    assert pod["terminationGracePeriodSeconds"] > UVICORN_GRACE_S + float(pre_stop[1])
    for name, svc in compose()["services"].items():
        if name.startswith("unigrasp"):
            assert _duration_s(svc["stop_grace_period"]) > UVICORN_GRACE_S, name


def test_pods_run_as_the_images_non_root_user() -> None:
    pod = k8s_objects()["Deployment"]["spec"]["template"]["spec"]
    [user] = [r for w, r in stages()[-1] if w == "USER"]
    uid, _, gid = user.partition(":")
    assert pod["securityContext"]["runAsNonRoot"] is True
    assert str(pod["securityContext"]["runAsUser"]) == uid != "0"
    assert str(pod["securityContext"]["runAsGroup"]) == gid
    assert _container()["securityContext"]["allowPrivilegeEscalation"] is False


def test_service_and_hpa_target_the_deployment() -> None:
    objs = k8s_objects()
    dep, svc, hpa = objs["Deployment"], objs["Service"], objs["HorizontalPodAutoscaler"]
    labels = dep["spec"]["template"]["metadata"]["labels"]
    assert dep["spec"]["selector"]["matchLabels"].items() <= labels.items()
    assert svc["spec"]["selector"].items() <= labels.items()
    port_names = {p["name"] for p in _container()["ports"]}
    assert all(p["targetPort"] in port_names for p in svc["spec"]["ports"])
    ref = hpa["spec"]["scaleTargetRef"]
    assert (ref["kind"], ref["name"]) == ("Deployment", dep["metadata"]["name"])
    assert hpa["apiVersion"] == "autoscaling/v2"
    [metric] = hpa["spec"]["metrics"]
    assert metric["resource"]["name"] == "cpu" and 0 < metric["resource"]["target"]["averageUtilization"] <= 100
    assert 2 <= hpa["spec"]["minReplicas"] <= hpa["spec"]["maxReplicas"]
    assert "cpu" in _container()["resources"]["requests"], "a CPU HPA needs CPU requests"
    refs = [e["configMapRef"]["name"] for e in _container()["envFrom"]]
    assert objs["ConfigMap"]["metadata"]["name"] in refs


# ---- compose --------------------------------------------------------------------------------------------------

def test_compose_runs_two_replicas_on_redis_behind_one_port() -> None:
    services = compose()["services"]
    app, lb = services["unigrasp"], services["lb"]
    assert "redis" in services
    assert app["deploy"]["replicas"] == 2
    assert "ports" not in app, "replicas cannot publish one host port: the load balancer does"
    assert app["environment"]["UNIGRASP_REDIS_URL"].startswith("redis://redis:")
    assert app["depends_on"]["redis"]["condition"] == "service_healthy"
    assert lb["ports"] == ["8000:8000"]
    assert (DOCKER / lb["volumes"][0].split(":")[0].removeprefix("./")).is_file()
    for name in ("unigrasp", "redis", "lb"):
        assert services[name]["healthcheck"]["test"][0] == "CMD", name


def test_compose_health_check_is_the_images() -> None:
    opts, cmd = healthcheck()
    for name, svc in compose()["services"].items():
        if name.startswith("unigrasp"):
            assert svc["healthcheck"]["test"] == ["CMD", *cmd], name
            assert _duration_s(svc["healthcheck"]["start_period"]) == _duration_s(opts["start-period"])


def test_compose_volumes_are_declared_and_replicas_do_not_share_a_data_folder() -> None:
    doc = compose()
    declared = set(doc["volumes"])
    for name, svc in doc["services"].items():
        for v in svc.get("volumes", []):
            source, target = v.split(":")[:2]
            if not source.startswith("."):
                assert source in declared, (name, source)
            # a starting server empties <data>/uploads: replicas must each have their own /data
            if svc.get("deploy", {}).get("replicas", 1) > 1:
                assert target != "/data", name
    assert "unigrasp-data" in declared and "redis-data" in declared


# ---- the Dockerfile, as text (hadolint is in test_dockerfile_lint.py) -------------------------------------------

def test_dockerfile_base_is_an_argument_defaulting_to_python_3_11_slim() -> None:
    pre = dict(r.split("=", 1) for w, r in stages()[0] if w == "ARG")
    assert pre["BASE_IMAGE"] == "python:3.11-slim"
    froms = [r for st in stages()[1:] for w, r in st if w == "FROM"]
    assert len(froms) >= 2, "multi-stage"
    # every stage starts from the base, but the runtime may start from scratch and take its whole
    # filesystem from a stage of the base (one layer without what that stage deleted)
    assert all(f.startswith("${BASE_IMAGE}") for f in froms[:-1])
    runtime = stages()[-1]
    if froms[-1].startswith("scratch"):
        copies = [r for w, r in runtime if w == "COPY"]
        roots = [c.split()[0].removeprefix("--from=") for c in copies
                 if c.startswith("--from=") and c.split()[-1] == "/"]
        assert roots, "a runtime from scratch copies a root filesystem"
        [src] = [st for st in stages()[1:] if st[0][1].split()[-1] == roots[0]]
        assert src[0][1].startswith("${BASE_IMAGE}")
    else:
        assert froms[-1].startswith("${BASE_IMAGE}")


def test_dockerfile_runtime_stage() -> None:
    runtime = stages()[-1]
    words = [w for w, _ in runtime]
    user = next(r for w, r in runtime if w == "USER")
    assert user.split(":")[0] not in ("0", "root")
    assert exec_form(next(r for w, r in runtime if w == "VOLUME")) == ["/data"]
    assert env_of(runtime)["UNIGRASP_DATA_DIR"] == "/data"
    port = next(r for w, r in runtime if w == "EXPOSE")
    cmd = exec_form(next(r for w, r in runtime if w == "CMD"))  # exec form: the server is PID 1, gets SIGTERM
    assert cmd[:2] == ["unigrasp", "serve"] and cmd[cmd.index("--port") + 1] == port
    assert cmd[cmd.index("--host") + 1] == "0.0.0.0"
    # the runtime stage copies the venv: no pip (no extras), and apt-get only for a runtime library
    runs = [r for w, r in runtime if w == "RUN"]
    assert not any("pip install" in r for r in runs)
    installed = {p for r in runs for m in re.finditer(r"apt-get install ([^&;]+)", r) for p in m.group(1).split()
                 if not p.startswith("-")}
    assert installed <= {"libgomp1"}, installed
    assert "COPY" in words and words.index("USER") > words.index("COPY")
    # the numba cache is baked at build time, where the runtime looks for it
    cache_dir = env_of(runtime)["NUMBA_CACHE_DIR"]
    run = " ".join(r for w, r in runtime if w == "RUN")
    assert "warm_up()" in run and cache_dir in run


def test_dockerfile_healthcheck_uses_urllib_on_healthz() -> None:
    opts, cmd = healthcheck()
    assert cmd[0] == "python" and "urllib.request" in cmd[2]
    port = next(r for w, r in stages()[-1] if w == "EXPOSE")
    url = re.search(r"http://127\.0\.0\.1:(\d+)(/\w+)", cmd[2])
    assert url and url.group(1) == port and url.group(2) in routes() and serves(url.group(2))
    assert url.group(2) == "/healthz"
    assert _duration_s(opts["start-period"]) >= 60
    assert _duration_s(opts["timeout"]) < _duration_s(opts["interval"])


def test_dockerignore_keeps_training_and_model_export_out() -> None:
    lines = [x.strip() for x in (ROOT / ".dockerignore").read_text().splitlines() if x.strip() and x[0] != "#"]
    assert lines[0] == "*", "the context is a whitelist"
    allowed = {x[1:].rstrip("/") for x in lines if x.startswith("!")}
    assert {"pyproject.toml", "README.md", "unigrasp", "service"} <= allowed
    assert not allowed & {"training", "model_export", "tests", ".venv", "data"}


def _exec_commands(obj: Any) -> list[list[str]]:
    """Every ``exec: {command: [...]}`` under a Kubernetes object (probes, lifecycle hooks)."""
    if isinstance(obj, dict):
        found = [obj["exec"]["command"]] if isinstance(obj.get("exec"), dict) else []
        return found + [c for v in obj.values() for c in _exec_commands(v)]
    if isinstance(obj, list):
        return [c for v in obj for c in _exec_commands(v)]
    return []


def test_exec_hooks_run_programs_the_image_has() -> None:
    """The runtime image holds only the tools docker/rootfs.py copies (no coreutils beyond them) and the venv's
    programs: a preStop hook or exec probe naming anything else would fail in the pod."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("rootfs", DOCKER / "rootfs.py")
    assert spec and spec.loader
    rootfs = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(rootfs)
    venv = {"python", "python3", "unigrasp"}
    commands = _exec_commands(_container())
    assert commands, "the Deployment has its preStop hook"
    for cmd in commands:
        assert cmd[0].rsplit("/", 1)[-1] in set(rootfs.TOOLS) | venv, cmd
