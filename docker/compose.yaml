# docker compose -f docker/compose.yaml up --build
# (CI has no Docker engine: scripts/container_smoke.sh builds and runs the
# image with buildah and podman, passing the hardening below as podman
# flags; this file itself is not read there.)
services:
  musculoplan:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: musculoplan:latest
    ports:
      - "127.0.0.1:8080:8080"
    environment:
      MUSCULOPLAN_LISTEN: "0.0.0.0:8080"
      MUSCULOPLAN_QUEUE: "64"
      MUSCULOPLAN_TIMEOUT_MS: "30000"
      MUSCULOPLAN_LOG_FORMAT: "json"
      RUST_LOG: "info"
    read_only: true
    cap_drop: [ALL]
    security_opt: ["no-new-privileges:true"]
    stop_grace_period: 40s   # > the compute limit, so in-flight plans finish
    restart: unless-stopped
