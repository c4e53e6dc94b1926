# The cell in containers, step by step in docs/containers.md (tests/test_containers.py runs those steps):
#   docker compose --profile sim up -d   the simulated cell (image panel-cell-sim for sim_robot)
#   docker compose up -d                 a real robot: set CELL_CONTROLLER_HOST, CELL_RWS_URL, CELL_FT_RDT_ADDRESS
# The images: `python3 docker/images.py cell` (the Dockerfile's targets cell and sim), or `docker compose build`.
# The api needs CELL_API_VIEWER_TOKEN, CELL_API_OPERATOR_TOKEN and CELL_API_ADMIN_TOKEN (in .env beside this file).
# Each service runs the same command as `cell up` runs locally (tests/test_compose.py checks it). Every
# service is a singleton on its cell: `--scale <service>=2` starts a second one that exits 3 (docs/containers.md).

x-service: &service
  image: panel-cell:latest  # the real cell's image: no simulator, no benchmarks
  build: {context: ., target: cell}
  restart: unless-stopped
  init: true  # docker-init as PID 1: signals reach python, children are reaped
  depends_on: [zenoh]
  networks: [cell]
  environment: &env
    CELL__BUS__CONNECT: '["tcp/zenoh:7447"]'
    CELL__BUS__LISTEN: '["tcp/0.0.0.0:7448"]'  # the loop's peers reach each other directly (gateway <-> motion); clients ignore it
    CELL__LOG__JSON: "true"

x-health: &health
  interval: 10s
  timeout: 5s
  retries: 3
  start_period: 30s

services:
  zenoh:
    image: eclipse/zenoh:1.10.2  # keep in step with eclipse-zenoh in pyproject.toml
    restart: unless-stopped
    init: true
    command: ["--listen", "tcp/0.0.0.0:7447", "--no-multicast-scouting"]
    # The bus has no authentication: published on the host's loopback only. Open it to the plant network
    # (routers of several cells meshing) deliberately, behind its firewall: "7447:7447".
    ports: ["127.0.0.1:7447:7447"]
    networks: [cell]
    healthcheck:
      <<: *health
      # the router listens on 7447 (0x1D17): /proc/net/tcp, nothing but busybox's grep in the image
      test: ["CMD-SHELL", "grep -q ':1D17 00000000:0000 0A' /proc/net/tcp"]
      start_period: 10s

  egm_gateway:
    <<: *service
    command: ["python", "-m", "services.egm_gateway"]
    environment:
      <<: *env
      CELL__EGM__BIND_HOST: "0.0.0.0"
      # only EGM packets from this address are accepted; resolved once at start, hence an address
      CELL__EGM__CONTROLLER_HOST: "${CELL_CONTROLLER_HOST:-172.30.66.20}"
      CELL__EGM__RWS_URL: "${CELL_RWS_URL:-http://sim_robot:8880}"
      CELL__EGM__ANSWER_DEADLINE_S:  # lock-step on a small host, as `make run-lockstep` (docs/containers.md); unset: the default
      CELL__EGM__PIPELINE:  # likewise (lock-step answers each packet with its own state's command); unset: 1
      # RWS credentials, passed through from the shell or .env when set (unset: the controller's default account)
      CELL_RWS_USER:
      CELL_RWS_PASSWORD:
    ports: ["6510:6510/udp"]  # EGM from the IRC5 (its UCdevice: this host's address, port 6510)
    # the 4 ms loop's threads under SCHED_FIFO (egm.realtime; docs/realtime.md); without these, the highest nice
    cap_add: [SYS_NICE]
    ulimits: {rtprio: 99}
    networks:
      cell:
        ipv4_address: 172.30.66.10  # the simulated controller sends EGM here
    healthcheck:
      <<: *health
      test: ["CMD", "python", "-m", "services.healthcheck", "egm_gateway"]

  motion:
    <<: *service
    command: ["python", "-m", "services.motion"]
    cap_add: [SYS_NICE]  # the 4 ms loop's threads under SCHED_FIFO (motion.realtime)
    ulimits: {rtprio: 99}
    environment:
      <<: *env
      CELL__MOTION__STATE_TIMEOUT_S:  # lock-step on a small host; unset: the default
    healthcheck:
      <<: *health
      test: ["CMD", "python", "-m", "services.healthcheck", "motion"]

  vision:
    <<: *service
    command: ["python", "-m", "services.vision"]
    volumes: ["vision-data:/cell/var/vision"]  # taught PBVS poses
    healthcheck:
      <<: *health
      test: ["CMD", "python", "-m", "services.healthcheck", "vision"]

  ft:
    <<: *service
    command: ["python", "-m", "services.ft"]
    environment:
      <<: *env
      CELL__FT__RDT_ADDRESS: "${CELL_FT_RDT_ADDRESS:-172.30.66.20:49152}"  # the Net F/T box (resolved once at start)
    volumes: ["ft-data:/cell/var/ft"]  # identified loads, one JSON per payload
    cap_add: [SYS_NICE]  # the sample loop and the guard under SCHED_FIFO (ft.realtime), below the loop's services
    ulimits: {rtprio: 99}
    healthcheck:
      <<: *health
      test: ["CMD", "python", "-m", "services.healthcheck", "ft"]

  process:
    <<: *service
    command: ["python", "-m", "services.process"]
    volumes: ["process-data:/cell/var/process"]  # the SQLite store: transitions, jobs, step poses, panel records
    environment:
      <<: *env
      CELL__PROCESS__GUARD_STALE_S:  # lock-step on a small host, as `make run-lockstep` (docs/containers.md); unset: the default
      CELL__PROCESS__GOAL_TIMEOUT_S:  # likewise: lock-step on a loaded host runs robot time slower than the wall
      CELL__PROCESS__STEP_DEADLINE_S:
      CELL__PROCESS__TRANSPORT_MARGIN_S:
    healthcheck:
      <<: *health
      test: ["CMD", "python", "-m", "services.healthcheck", "process"]

  api:
    <<: *service
    command: ["python", "-m", "services.api"]
    environment:
      <<: *env
      CELL__API__HOST: "0.0.0.0"
      # bearer tokens (no default secret): compose refuses to start without them
      CELL__API__TOKENS: '[{"user": "viewer", "role": "viewer", "env": "CELL_API_VIEWER_TOKEN"},
        {"user": "operator", "role": "operator", "env": "CELL_API_OPERATOR_TOKEN"},
        {"user": "admin", "role": "admin", "env": "CELL_API_ADMIN_TOKEN"}]'
      CELL_API_VIEWER_TOKEN: "${CELL_API_VIEWER_TOKEN:?set CELL_API_VIEWER_TOKEN (a long random string, in .env)}"
      CELL_API_OPERATOR_TOKEN: "${CELL_API_OPERATOR_TOKEN:?set CELL_API_OPERATOR_TOKEN (in .env)}"
      CELL_API_ADMIN_TOKEN: "${CELL_API_ADMIN_TOKEN:?set CELL_API_ADMIN_TOKEN (in .env)}"
    ports: ["${CELL_API_PORT:-8080}:8080"]
    volumes:
      - "api-data:/cell/var/api"  # the audit log (audit.jsonl)
      - "recordings:/cell/var/recordings"  # one MCAP file per job
    healthcheck:
      <<: *health
      test: ["CMD", "python", "-m", "services.healthcheck", "api"]

  opcua:
    <<: *service
    command: ["python", "-m", "services.opcua"]
    environment:
      <<: *env
      CELL__OPCUA__HOST: "0.0.0.0"
      # user names and passwords (no default secret): compose refuses to start without them
      CELL__OPCUA__USERS: '[{"user": "viewer", "role": "viewer", "env": "CELL_OPCUA_VIEWER_PASSWORD"},
        {"user": "operator", "role": "operator", "env": "CELL_OPCUA_OPERATOR_PASSWORD"}]'
      CELL_OPCUA_VIEWER_PASSWORD: "${CELL_OPCUA_VIEWER_PASSWORD:?set CELL_OPCUA_VIEWER_PASSWORD (in .env)}"
      CELL_OPCUA_OPERATOR_PASSWORD: "${CELL_OPCUA_OPERATOR_PASSWORD:?set CELL_OPCUA_OPERATOR_PASSWORD (in .env)}"
    ports: ["${CELL_OPCUA_PORT:-4840}:4840"]
    volumes: ["opcua-data:/cell/var/opcua"]  # the server's certificate (made on first start) and its audit log
    healthcheck:
      <<: *health
      test: ["CMD", "python", "-m", "services.healthcheck", "opcua"]

  viz:
    <<: *service
    command: ["python", "-m", "services.viz"]
    environment:
      <<: *env
      CELL__VIZ__HOST: "0.0.0.0"
    # Foxglove's protocol has no authentication (the server takes nothing from its clients, it only shows):
    # published on the host's loopback, reach it through an SSH tunnel or set CELL_VIZ_BIND on a cell network
    ports: ["${CELL_VIZ_BIND:-127.0.0.1}:${CELL_VIZ_PORT:-8765}:8765"]
    healthcheck:
      <<: *health
      test: ["CMD", "python", "-m", "services.healthcheck", "viz"]

  sim_robot:
    <<: *service
    image: panel-cell-sim:latest  # the cell's image and the simulator's dependencies (pybullet)
    build: {context: ., target: sim}
    profiles: ["sim"]
    command: ["python", "-m", "services.sim_robot"]
    environment:
      <<: *env
      CELL__SIM__MODE:  # "lockstep" on a small host, as `make run-lockstep` (docs/containers.md); unset: the cell file's
      CELL__SIM__LOCKSTEP_TIMEOUT_S:
      CELL__SIM__EGM_REMOTE: "172.30.66.10:6510"  # egm_gateway (resolved once at start, hence an address)
      CELL__SIM__EGM_BIND: "0.0.0.0:0"
      CELL__SIM__RWS_BIND: "0.0.0.0:8880"
      CELL__SIM__RDT_BIND: "0.0.0.0:49152"
    cap_add: [SYS_NICE]  # in real time the simulated controller's 4 ms tick and its F/T box run under SCHED_FIFO
    ulimits: {rtprio: 99}
    networks:
      cell:
        ipv4_address: 172.30.66.20  # egm_gateway and ft talk to the simulated controller and F/T box here
    healthcheck:
      <<: *health
      test: ["CMD", "python", "-m", "services.healthcheck", "sim_robot"]

networks:
  cell:
    ipam:
      config:
        # fixed addresses (.10 gateway, .20 simulator) below .128, containers' own addresses from .128 up
        - subnet: 172.30.66.0/24
          ip_range: 172.30.66.128/25

volumes:
  process-data:
  ft-data:
  vision-data:
  api-data:
  opcua-data:
  recordings:
