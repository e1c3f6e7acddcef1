# syntax=docker/dockerfile:1
# musculoplan HTTP service. Build from the repository root:
#   docker build -f docker/Dockerfile -t musculoplan .
#
# The last stage (`runtime`, the default target) compiles the binary in a
# Rust image. The `prebuilt` target packs an already built binary instead,
# from a context directory that holds it as `musculoplan`:
#   docker build -f docker/Dockerfile --target prebuilt -t musculoplan DIR
# Both share every runtime setting (user, environment, health check, stop
# signal) through the `runtime-base` stage, so the two images differ only in
# where the binary came from. RUNTIME_BASE swaps the base image for one with
# the same layout (scripts/container_smoke.sh builds such a base locally, as
# no registry is reachable where it runs).
ARG RUNTIME_BASE=gcr.io/distroless/cc-debian12:nonroot

# --- build: the release binary -------------------------------------------
FROM rust:1.95-bookworm AS build
WORKDIR /src
COPY . .
RUN --mount=type=cache,target=/usr/local/cargo/registry \
    --mount=type=cache,target=/src/target \
    cargo build --release --locked --bin musculoplan \
    && cp target/release/musculoplan /musculoplan

# --- runtime-base: glibc + libgcc only, runs as an unprivileged user -------
FROM ${RUNTIME_BASE} AS runtime-base
ENV MUSCULOPLAN_LISTEN=0.0.0.0:8080 \
    MUSCULOPLAN_LOG_FORMAT=json \
    RUST_LOG=info
EXPOSE 8080
USER nonroot:nonroot
# The image has no shell or curl: the binary probes its own /healthz.
HEALTHCHECK --interval=15s --timeout=5s --start-period=5s --retries=3 \
    CMD ["/usr/local/bin/musculoplan", "healthcheck"]
# SIGTERM (docker stop) drains in-flight requests before exiting.
STOPSIGNAL SIGTERM
ENTRYPOINT ["/usr/local/bin/musculoplan"]
CMD ["serve"]

# --- prebuilt: the runtime around a binary built outside the image --------
FROM runtime-base AS prebuilt
COPY musculoplan /usr/local/bin/musculoplan

# --- runtime (default): the runtime around the binary built above ---------
FROM runtime-base AS runtime
COPY --from=build /musculoplan /usr/local/bin/musculoplan
