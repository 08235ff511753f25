# syntax=docker/dockerfile:1
# The UniGrasp service image. From the repository root:
#
#     docker build -f docker/Dockerfile -t unigrasp:0.1.0 .
#     docker run --rm -p 8000:8000 -v unigrasp-data:/data unigrasp:0.1.0
#
# The build context is a whitelist (.dockerignore): pyproject.toml, README.md, unigrasp/, service/,
# docker/slim_venv.py, docker/rootfs.py, models/ when it exists, and wheelhouse/ when an offline build
# brings its wheels (docker/check.sh).
# training/ and model_export/ are not in the context, so the wheel built here does not contain them.
ARG BASE_IMAGE=python:3.11-slim

# ---- build: a virtualenv with `pip install unigrasp[redis]`, trimmed ---------------------------------------
FROM ${BASE_IMAGE} AS build
ENV PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PIP_ROOT_USER_ACTION=ignore
# strip (binutils), for the venv's shared libraries: in this stage only. The slim Python image lacks it;
# docker/check.sh's offline base brings it.
# hadolint ignore=DL3008
RUN if ! command -v strip >/dev/null; then \
        apt-get update && apt-get install -y --no-install-recommends binutils && rm -rf /var/lib/apt/lists/*; \
    fi
WORKDIR /src
COPY . .
# With a wheelhouse/ in the context, install from it alone (no network); else from the index.
# The redis extra is the client for UNIGRASP_REDIS_URL (replicas sharing hands); everything else is the
# service's own dependency list. slim_venv.py drops what no running service reads (distributions only
# trimesh[easy] asks for, C/C++ headers and sources, static libraries, test suites, libraries nothing links,
# bytecode, symbols; duplicate shared libraries become symlinks), then pip itself goes.
# models/ is optional: an empty folder means the baseline only.
RUN python3 -m venv /opt/unigrasp/venv \
 && if ls wheelhouse/*.whl >/dev/null 2>&1; then export PIP_NO_INDEX=1 PIP_FIND_LINKS=/src/wheelhouse; fi \
 && /opt/unigrasp/venv/bin/pip install --no-cache-dir ".[redis]" \
 && /opt/unigrasp/venv/bin/python docker/slim_venv.py /opt/unigrasp/venv \
 && /opt/unigrasp/venv/bin/python -m pip uninstall --yes --quiet pip setuptools \
 && find /opt/unigrasp/venv -name __pycache__ -type d -prune -exec rm -rf {} + \
 && mkdir -p /opt/unigrasp/models /opt/unigrasp/numba-cache \
 && if [ -d models ]; then cp -a models/. /opt/unigrasp/models/; fi

# ---- rootfs: the runtime's whole filesystem, taken from the base image --------------------------------------
FROM ${BASE_IMAGE} AS rootfs
# pinocchio's wheels (pin, coal) load the system's OpenMP runtime, libgomp.so.1, which slim images lack.
# hadolint ignore=DL3008
RUN if ! python3 -c "import ctypes.util as u, sys; sys.exit(u.find_library('gomp') is None)"; then \
        apt-get update && apt-get install -y --no-install-recommends libgomp1 && rm -rf /var/lib/apt/lists/*; \
    fi \
 && groupadd --system --gid 10001 unigrasp \
 && useradd --system --uid 10001 --gid unigrasp --home-dir /home/unigrasp --create-home \
            --shell /usr/sbin/nologin unigrasp
COPY --from=build /opt/unigrasp /opt/unigrasp
COPY --from=build /src/docker/rootfs.py /usr/local/lib/unigrasp-rootfs.py
# /rootfs: the interpreter and its standard library (less ensurepip, idlelib, lib2to3, tkinter, the tests,
# its bytecode), the virtualenv, sh and a few tools, every shared library those load (ldd), users,
# certificates, loader and name-service configuration, and dpkg's status entries of the packages it took
# from. Not apt, dpkg, perl, binutils (check.sh's base brings it for the build stage), documentation,
# translations or caches.
RUN python3 /usr/local/lib/unigrasp-rootfs.py /rootfs /opt/unigrasp

# ---- runtime: that filesystem, a non-root user ------------------------------------------------------------
# FROM scratch with one layer of it: files deleted in a layer above the base would still be in the image.
# The base image's environment (PATH, LANG) is set again here, since scratch has none.
FROM scratch AS runtime
COPY --from=rootfs /rootfs /
ENV PATH=/opt/unigrasp/venv/bin:/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
    LANG=C.UTF-8 \
    PYTHONUNBUFFERED=1 \
    NUMBA_CACHE_DIR=/opt/unigrasp/numba-cache \
    UNIGRASP_DATA_DIR=/data \
    UNIGRASP_MODELS_DIR=/opt/unigrasp/models
# Compile the numba IK kernels now, into NUMBA_CACHE_DIR, so that a container's start loads them from
# the cache instead of compiling (~25 s). numba needs the folder writable (it probes it with a temporary
# file and falls back to compiling when it is not): it belongs to the runtime user. The same run, as root,
# writes the bytecode of every module the server imports (the command, the app, uvicorn's HTTP stack, the
# Redis client, the grasp path), standard library included, and of nothing else (slim_venv.py and rootfs.py
# left none).
RUN python -c "import unigrasp.cli, service.app, uvicorn.main, uvicorn.protocols.http.h11_impl, uvicorn.lifespan.on, uvicorn.loops.asyncio, redis, collada; from unigrasp.inference.predictor import warm_up; service.app.create_app(); print(f'warm-up {warm_up():.1f} s')" \
 && mkdir -p /data \
 && chown -R unigrasp:unigrasp /data /opt/unigrasp/numba-cache
USER 10001:10001
WORKDIR /home/unigrasp
VOLUME ["/data"]
EXPOSE 8000
# Liveness without curl. /healthz answers once the start (store, models, warm-up grasp) is done, so the
# start period covers that: ~12 s with the baked numba cache, 86 s measured with a cold one (another CPU
# model than the build's) on 2 busy CPUs. Failures inside it do not count, a success ends it.
HEALTHCHECK --interval=15s --timeout=5s --start-period=180s --retries=3 \
    CMD ["python", "-c", "import sys, urllib.request as u; sys.exit(0 if u.urlopen('http://127.0.0.1:8000/healthz', timeout=4).status == 200 else 1)"]
# Exec form: the server is PID 1 and gets SIGTERM itself; uvicorn then stops accepting connections and
# lets in-flight requests finish (up to 30 s; give the orchestrator's stop timeout more than that).
STOPSIGNAL SIGTERM
CMD ["unigrasp", "serve", "--host", "0.0.0.0", "--port", "8000"]
