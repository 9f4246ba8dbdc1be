# Two sites and a router (docs/deployment.md):
#
#   operator_site: master-hw, master ── operator-router ─┐
#                                                         router (on both networks)
#   remote_site:   slave, slave-hw   ── remote-router ───┘
#
# Every service is a Zenoh client of its own site's router; the site routers join through
# the central router, the only path between the sites. Configs come from ./deploy. Both
# networks are internal: nothing in the stack reaches beyond this machine.
#
#   docker compose -p teleop up --build            # lockstep demo, then the services exit
#   TELEOP_CLOCK=realtime docker compose up        # wall-clock loops
#   docker compose --profile recorder up           # + the recorder: ./recordings/teleop.rrd
#   docker compose --profile impairment up         # + netem delay/loss on the router
#   docker compose --profile two-cells up          # + cell1, and one recorder of both cells:
#                                                  #   ./recordings/cell0|cell1/teleop.rrd
#   TELEOP_RECORDING_ID=run-42 docker compose up   # one recording id for every service
#   TELEOP_BASE_IMAGE=teleop-base:bookworm docker compose build   # no registry: .ci/base-image
#
# Compose v2 (`docker compose`) and v1 (Debian's `docker-compose` 1.29) both read this file,
# hence no top-level `name:` (v1 rejects it): the project name is `-p NAME`, or the folder's.
x-teleop: &teleop
  image: ${TELEOP_IMAGE:-teleop:0.1.0}
  build:
    context: .
    args:
      # python:3.11-slim unless a local base is given (.ci/base-image, docs/deployment.md).
      BASE: ${TELEOP_BASE_IMAGE:-python:3.11-slim}
  init: true
  volumes:
    - ./deploy:/deploy:ro
  environment: &teleop-env
    # One recording id for every process of the run (config field recorder.recording_id).
    TELEOP__RECORDER__RECORDING_ID: ${TELEOP_RECORDING_ID:-teleop-compose}
    TELEOP__RUN__CLOCK: ${TELEOP_CLOCK:-sim}
    # A site's hardware and controller run in two containers here, with no shared socket
    # directory: their joint states and torques go over Zenoh (docs/deployment.md).
    TELEOP__TRANSPORT__SITE_LINK: zenoh

services:
  router:
    <<: *teleop
    command: ["run", "router", "--config", "/deploy/router.toml"]
    environment:
      <<: *teleop-env
      TELEOP_ROUTER_NAME: router
    networks: [operator_site, remote_site]
    restart: unless-stopped

  operator-router:
    <<: *teleop
    command: ["run", "router", "--config", "/deploy/operator-router.toml"]
    environment:
      <<: *teleop-env
      TELEOP_ROUTER_NAME: operator-router
    networks: [operator_site]
    depends_on: [router]
    restart: unless-stopped

  remote-router:
    <<: *teleop
    command: ["run", "router", "--config", "/deploy/remote-router.toml"]
    environment:
      <<: *teleop-env
      TELEOP_ROUTER_NAME: remote-router
    networks: [remote_site]
    depends_on: [router]
    restart: unless-stopped

  master-hw:
    <<: *teleop
    command: ["run", "master-hw", "--config", "/deploy/operator.toml"]
    networks: [operator_site]
    depends_on: [operator-router]

  master:
    <<: *teleop
    command: ["run", "master", "--config", "/deploy/operator.toml"]
    networks: [operator_site]
    depends_on: [operator-router]

  slave:
    <<: *teleop
    command: ["run", "slave", "--config", "/deploy/remote.toml"]
    networks: [remote_site]
    depends_on: [remote-router]

  slave-hw:
    <<: *teleop
    command: ["run", "slave-hw", "--config", "/deploy/remote.toml"]
    networks: [remote_site]
    depends_on: [remote-router]

  recorder:
    <<: *teleop
    profiles: [recorder]
    command: ["run", "recorder", "--config", "/deploy/recorder.toml"]
    volumes:
      - ./deploy:/deploy:ro
      - ${TELEOP_RECORDINGS:-./recordings}:/recordings
    networks: [operator_site]
    depends_on: [router]

  # Profile two-cells: a second cell, cell1, through the same routers (its keys and sender
  # ids differ in the cell name only), and one recorder of both cells, each into a recording
  # of its own: id <recording id>-<cell>, file /recordings/<cell>/teleop.rrd
  # (docs/deployment.md, "Two cells and one recorder").
  master-hw-cell1:
    <<: *teleop
    profiles: [two-cells]
    command: ["run", "master-hw", "--config", "/deploy/operator.toml"]
    environment: &cell1-env
      <<: *teleop-env
      TELEOP__CELL: cell1
      TELEOP__TRANSPORT__CELL: cell1
    networks: [operator_site]
    depends_on: [operator-router]

  master-cell1:
    <<: *teleop
    profiles: [two-cells]
    command: ["run", "master", "--config", "/deploy/operator.toml"]
    environment: *cell1-env
    networks: [operator_site]
    depends_on: [operator-router]

  slave-cell1:
    <<: *teleop
    profiles: [two-cells]
    command: ["run", "slave", "--config", "/deploy/remote.toml"]
    environment: *cell1-env
    networks: [remote_site]
    depends_on: [remote-router]

  slave-hw-cell1:
    <<: *teleop
    profiles: [two-cells]
    command: ["run", "slave-hw", "--config", "/deploy/remote.toml"]
    environment: *cell1-env
    networks: [remote_site]
    depends_on: [remote-router]

  recorder-cells:
    <<: *teleop
    profiles: [two-cells]
    command: ["run", "recorder", "--config", "/deploy/recorder.toml"]
    environment:
      <<: *teleop-env
      TELEOP__RECORDER__CELLS: '["cell0", "cell1"]'
    volumes:
      - ./deploy:/deploy:ro
      - ${TELEOP_RECORDINGS:-./recordings}:/recordings
    networks: [operator_site]
    depends_on: [router]

  impairment:
    <<: *teleop
    profiles: [impairment]
    network_mode: "service:router"
    cap_add: [NET_ADMIN]
    entrypoint: ["/bin/sh", "/deploy/impair.sh"]
    command: []
    environment:
      IMPAIR_DELAY_MS: ${IMPAIR_DELAY_MS:-20}
      IMPAIR_JITTER_MS: ${IMPAIR_JITTER_MS:-0}
      IMPAIR_LOSS_PCT: ${IMPAIR_LOSS_PCT:-0}
    depends_on: [router]

networks:
  operator_site:
    internal: true
  remote_site:
    internal: true
