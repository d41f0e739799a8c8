# biandan on several machines' worth of replicas, sharing one PostgreSQL queue,
# behind nginx. Not run in this project's CI (its machines have no container
# engine); the settings are the ones the cluster tests use (tests/cluster.rs).
#
#   docker compose -f examples/compose/compose.yaml up --build --scale biandan=3
#
# Then http://localhost:8080/ (the page) and http://localhost:8080/v1/... (the API).
name: biandan

services:
  postgres:
    image: postgres:15
    environment:
      POSTGRES_USER: biandan
      POSTGRES_PASSWORD: change-me
      POSTGRES_DB: biandan
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD", "pg_isready", "-U", "biandan", "-d", "biandan"]
      interval: 2s
      retries: 30
    networks: [biandan]

  biandan:
    build: ../..
    # each replica: its own worker pool, claims jobs and chunks from the shared queue
    deploy:
      replicas: 3
    environment:
      BIANDAN_DATABASE_URL: postgres://biandan:change-me@postgres:5432/biandan
      BIANDAN_LISTEN: 0.0.0.0:8080
      # clients authenticate with one of these (Authorization: Bearer …);
      # or set BIANDAN_ALLOW_UNAUTHENTICATED=true if the proxy does it
      BIANDAN_API_KEYS: change-me-too
      # the proxy's address: its X-Forwarded-For names the client (rate limits)
      BIANDAN_TRUSTED_PROXIES: 172.28.0.2
      BIANDAN_RATE_LIMIT: "20"
      # one worker per core of the replica's machine (default: all cores)
      BIANDAN_WORKERS: "2"
      # a dead replica's running jobs and chunks are claimed again after this
      BIANDAN_LEASE_SECONDS: "30"
      # cells per chunk of a big sweep or basin
      BIANDAN_CHUNK_CELLS: "256"
      BIANDAN_LOG_FORMAT: json
    depends_on:
      postgres:
        condition: service_healthy
    networks: [biandan]

  proxy:
    image: nginx:1.27
    ports:
      - "8080:80"
    volumes:
      - ./nginx.conf:/etc/nginx/conf.d/default.conf:ro
    depends_on: [biandan]
    networks:
      biandan:
        ipv4_address: 172.28.0.2

networks:
  biandan:
    ipam:
      config:
        - subnet: 172.28.0.0/16

volumes:
  pgdata:
