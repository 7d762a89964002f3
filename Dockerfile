# Multi-stage build of the vibrolab server. Untested here (no Docker engine on the
# development machines); `docker compose config` validates docker-compose.yml.
FROM rust:1.95-bookworm AS build
WORKDIR /src
COPY . .
RUN cargo build --release -p vibrolab-server --bin vibrolab

# The web UI's one npm dependency (uPlot), pinned by web/package-lock.json.
FROM node:20-bookworm-slim AS web
WORKDIR /web
COPY web/ .
RUN npm ci --omit=dev --no-audit --no-fund

FROM debian:bookworm-slim
RUN apt-get update && apt-get install -y --no-install-recommends ca-certificates && rm -rf /var/lib/apt/lists/* \
    && useradd --system --home /var/lib/vibrolab vibrolab && mkdir -p /var/lib/vibrolab && chown vibrolab /var/lib/vibrolab
COPY --from=build /src/target/release/vibrolab /usr/local/bin/vibrolab
COPY --from=web /web /usr/share/vibrolab/web
USER vibrolab
WORKDIR /var/lib/vibrolab
ENV VIBROLAB_ADDR=0.0.0.0:8080 VIBROLAB_DATA_DIR=/var/lib/vibrolab VIBROLAB_WEB_DIR=/usr/share/vibrolab/web
EXPOSE 8080
HEALTHCHECK CMD ["/bin/sh", "-c", "exec 3<>/dev/tcp/127.0.0.1/8080"]
ENTRYPOINT ["vibrolab"]
CMD ["serve"]
