# syntax=docker/dockerfile:1
# biandan: multi-stage build (cargo-chef caches the dependency layer), a slim
# non-root runtime that works with a read-only root and a volume for /data.

FROM rust:1.95-slim-bookworm AS chef
WORKDIR /src
ENV SQLX_OFFLINE=true
RUN cargo install cargo-chef --locked --version 0.1.73

FROM chef AS planner
COPY . .
RUN cargo chef prepare --recipe-path recipe.json

FROM chef AS builder
COPY --from=planner /src/recipe.json recipe.json
RUN cargo chef cook --release --recipe-path recipe.json
COPY . .
RUN cargo build --release --bin biandan

FROM debian:bookworm-slim AS runtime
RUN useradd --system --uid 10001 --home-dir /data --shell /usr/sbin/nologin biandan \
    && mkdir -p /data && chown biandan /data
COPY --from=builder /src/target/release/biandan /usr/local/bin/biandan
USER 10001
VOLUME ["/data"]
# A non-loopback address needs API keys: run with -e BIANDAN_API_KEYS=key1,key2
# (or -e BIANDAN_ALLOW_UNAUTHENTICATED=true behind a trusted proxy).
ENV BIANDAN_LISTEN=0.0.0.0:8080 \
    BIANDAN_DATA_DIR=/data \
    RUST_LOG=info
EXPOSE 8080
HEALTHCHECK --interval=30s --timeout=3s --start-period=5s --retries=3 \
    CMD ["/usr/local/bin/biandan", "health", "--url", "http://127.0.0.1:8080/healthz"]
ENTRYPOINT ["/usr/local/bin/biandan"]
CMD ["serve"]
