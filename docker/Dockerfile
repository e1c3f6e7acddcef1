# syntax=docker/dockerfile:1
# musculoplan HTTP service. Build from the repository root:
#   docker build -f docker/Dockerfile -t musculoplan .
# (No Docker engine runs on the development machines or in CI: this file is
# kept simple and is not exercised by the tests.)

# --- build: the release binary -------------------------------------------
FROM rust:1.95-bookworm AS build
WORKDIR /src
COPY . .
RUN --mount=type=cache,target=/usr/local/cargo/registry \
    --mount=type=cache,target=/src/target \
    cargo build --release --locked --bin musculoplan \
    && cp target/release/musculoplan /musculoplan

# --- runtime: glibc + libgcc only, runs as an unprivileged user ------------
FROM gcr.io/distroless/cc-debian12:nonroot
COPY --from=build /musculoplan /usr/local/bin/musculoplan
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
