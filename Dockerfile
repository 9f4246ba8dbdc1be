# The teleop image: every service of a deployment (`teleop run NAME`), see compose.yaml and
# docs/deployment.md. pybullet, zenoh and rerun install from wheels: no compiler needed.
FROM python:3.11-slim

# iproute2: `tc` for the optional impairment container (netem on the router's interfaces).
RUN apt-get update \
    && apt-get install -y --no-install-recommends iproute2 \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /opt/teleop
COPY pyproject.toml README.md ./
COPY teleop_core ./teleop_core
COPY teleop_kernels ./teleop_kernels
COPY sim_hw ./sim_hw
COPY services ./services
COPY dashboards ./dashboards
# The compiled controller kernels (numba) are built once here, into the image's cache.
RUN pip install --no-cache-dir . \
    && teleop version \
    && python -c "from services.config import load_config; from services.nodes import build; build.compile_kernels(load_config(None, {}))"

ENV PYTHONUNBUFFERED=1
# Configs are mounted here (compose.yaml: ./deploy:/deploy:ro).
VOLUME ["/deploy"]
ENTRYPOINT ["teleop"]
CMD ["--help"]
