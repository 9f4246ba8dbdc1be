# The teleop image: every service of a deployment (`teleop run NAME`), see compose.yaml and
# docs/deployment.md. pybullet, zenoh and rerun install from wheels: no compiler needed.
#
# BASE: any Debian-like image with python3 3.11 and the venv module. The default is the
# official python:3.11-slim; where no registry is reachable, a local Debian bookworm root
# made by .ci/base-image (docker build --build-arg BASE=teleop-base:bookworm .).
ARG BASE=python:3.11-slim
FROM ${BASE}

# iproute2: `tc` for the optional impairment container (netem on the router's interfaces).
RUN apt-get update \
    && apt-get install -y --no-install-recommends iproute2 \
    && rm -rf /var/lib/apt/lists/*

# A virtual environment: the same on both bases (Debian's own python3 refuses a system-wide
# pip install, PEP 668).
RUN python3 -m venv /opt/venv
ENV PATH=/opt/venv/bin:$PATH \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PYTHONUNBUFFERED=1

WORKDIR /opt/teleop
# The dependencies first, in a layer of their own: a change of the sources rebuilds only the
# layers below this one.
COPY pyproject.toml ./
RUN python -c "import tomllib; print('\n'.join(tomllib.load(open('pyproject.toml', 'rb'))['project']['dependencies']))" > /tmp/requirements.txt \
    && pip install --no-cache-dir -r /tmp/requirements.txt \
    && rm /tmp/requirements.txt
COPY README.md ./
COPY teleop_core ./teleop_core
COPY teleop_wire ./teleop_wire
COPY teleop_kernels ./teleop_kernels
COPY sim_hw ./sim_hw
COPY teleop_records ./teleop_records
COPY teleop_config ./teleop_config
COPY services ./services
COPY dashboards ./dashboards
# The compiled controller kernels (numba) are built once here, into the image's cache.
RUN pip install --no-cache-dir --no-deps . \
    && teleop version \
    && python -c "from teleop_config.cell import load_config; from services.nodes import build; build.compile_kernels(load_config(None, {}))"

# Configs are mounted here (compose.yaml: ./deploy:/deploy:ro).
VOLUME ["/deploy"]
ENTRYPOINT ["teleop"]
CMD ["--help"]
