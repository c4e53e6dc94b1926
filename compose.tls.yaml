# The bus on Zenoh's TLS with mutual authentication and access control by certificate, over compose.yaml
# (services/common/bus_security.py; docs/containers.md, "The bus on TLS"):
#   cell certs certs --host zenoh --owner 10001     # once: the CA and one certificate per identity, in ./certs
#   docker compose -f compose.yaml -f compose.tls.yaml --profile sim up -d
# Each container gets the CA, its own certificate and key as secrets (/run/secrets), and nothing else.
# tests/test_compose.py checks this file against compose.yaml and bus_security.IDENTITIES.

secrets:
  ca.pem: {file: ./certs/ca.pem}
  router.pem: {file: ./certs/router.pem}
  router.key: {file: ./certs/router.key}
  egm_gateway.pem: {file: ./certs/egm_gateway.pem}
  egm_gateway.key: {file: ./certs/egm_gateway.key}
  motion.pem: {file: ./certs/motion.pem}
  motion.key: {file: ./certs/motion.key}
  vision.pem: {file: ./certs/vision.pem}
  vision.key: {file: ./certs/vision.key}
  ft.pem: {file: ./certs/ft.pem}
  ft.key: {file: ./certs/ft.key}
  process.pem: {file: ./certs/process.pem}
  process.key: {file: ./certs/process.key}
  api.pem: {file: ./certs/api.pem}
  api.key: {file: ./certs/api.key}
  opcua.pem: {file: ./certs/opcua.pem}
  opcua.key: {file: ./certs/opcua.key}
  viz.pem: {file: ./certs/viz.pem}
  viz.key: {file: ./certs/viz.key}
  sim_robot.pem: {file: ./certs/sim_robot.pem}
  sim_robot.key: {file: ./certs/sim_robot.key}
  sim_cameras.pem: {file: ./certs/sim_cameras.pem}
  sim_cameras.key: {file: ./certs/sim_cameras.key}
  zenoh-router.json5: {file: ./certs/zenoh-router.json5}

services:
  zenoh:
    command: ["--config", "/run/secrets/zenoh-router.json5"]
    secrets: [ca.pem, router.pem, router.key, zenoh-router.json5]
  egm_gateway:
    environment:
      CELL__BUS__CONNECT: '["tls/zenoh:7447"]'
      CELL__BUS__LISTEN: '["tls/0.0.0.0:7448"]'
      CELL__BUS__TLS_DIR: /run/secrets
    secrets: [ca.pem, egm_gateway.pem, egm_gateway.key]
  motion:
    environment:
      CELL__BUS__CONNECT: '["tls/zenoh:7447"]'
      CELL__BUS__LISTEN: '["tls/0.0.0.0:7448"]'
      CELL__BUS__TLS_DIR: /run/secrets
    secrets: [ca.pem, motion.pem, motion.key]
  vision:
    environment:
      CELL__BUS__CONNECT: '["tls/zenoh:7447"]'
      CELL__BUS__LISTEN: '["tls/0.0.0.0:7448"]'
      CELL__BUS__TLS_DIR: /run/secrets
    secrets: [ca.pem, vision.pem, vision.key]
  ft:
    environment:
      CELL__BUS__CONNECT: '["tls/zenoh:7447"]'
      CELL__BUS__LISTEN: '["tls/0.0.0.0:7448"]'
      CELL__BUS__TLS_DIR: /run/secrets
    secrets: [ca.pem, ft.pem, ft.key]
  process:
    environment:
      CELL__BUS__CONNECT: '["tls/zenoh:7447"]'
      CELL__BUS__LISTEN: '["tls/0.0.0.0:7448"]'
      CELL__BUS__TLS_DIR: /run/secrets
    secrets: [ca.pem, process.pem, process.key]
  api:
    environment:
      CELL__BUS__CONNECT: '["tls/zenoh:7447"]'
      CELL__BUS__LISTEN: '["tls/0.0.0.0:7448"]'
      CELL__BUS__TLS_DIR: /run/secrets
    secrets: [ca.pem, api.pem, api.key]
  opcua:
    environment:
      CELL__BUS__CONNECT: '["tls/zenoh:7447"]'
      CELL__BUS__LISTEN: '["tls/0.0.0.0:7448"]'
      CELL__BUS__TLS_DIR: /run/secrets
    secrets: [ca.pem, opcua.pem, opcua.key]
  viz:
    environment:
      CELL__BUS__CONNECT: '["tls/zenoh:7447"]'
      CELL__BUS__LISTEN: '["tls/0.0.0.0:7448"]'
      CELL__BUS__TLS_DIR: /run/secrets
    secrets: [ca.pem, viz.pem, viz.key]
  sim_robot:
    environment:
      CELL__BUS__CONNECT: '["tls/zenoh:7447"]'
      CELL__BUS__LISTEN: '["tls/0.0.0.0:7448"]'
      CELL__BUS__TLS_DIR: /run/secrets
    secrets: [ca.pem, sim_robot.pem, sim_robot.key, sim_cameras.pem, sim_cameras.key]
