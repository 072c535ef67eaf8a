# demd with TLS and tokens, its job store on a named volume. From the repository root:
#   CONTAINER_UID=10001 deploy/make-test-secrets deploy/secrets   # or the site's cert, key, tokens
#   podman-compose -p demd -f deploy/compose.yaml up -d   # or: docker compose -p demd -f deploy/compose.yaml up -d
#   demctl --server localhost:50051 --ca deploy/secrets/demd_ca.pem \
#          --token-file deploy/secrets/demd_admin_token list
# The secret files are bind-mounted read-only at /run/secrets/NAME. demd runs as uid 10001 and
# refuses a token file that group or others can read, so demd_tokens and demd_key.pem must be
# mode 600 and owned by 10001 on the host (make-test-secrets does it with CONTAINER_UID=10001;
# rootless podman: `podman unshare chown 10001:10001 FILE`).
# Only for a local trial without TLS (never on a shared network): see deploy/README.md, "--insecure".
services:
  demd:
    image: localhost/demd:0.1.0
    build:
      context: ..
      dockerfile: deploy/Dockerfile
      args:
        DEM_ISA: x86-64-v3
    command:
      - serve
      - --listen=0.0.0.0:50051
      - --data-dir=/var/lib/demd
      - --tls-cert=/run/secrets/demd_cert.pem
      - --tls-key=/run/secrets/demd_key.pem
      - --tokens=/run/secrets/demd_tokens
      - --workers=1
      - --checkpoint-interval=10min
    ports:
      - "50051:50051"
    volumes:
      - demd-data:/var/lib/demd
    secrets:
      - demd_cert.pem
      - demd_key.pem
      - demd_tokens
      - demd_ca.pem
    environment:
      # The health probe dials 127.0.0.1 and checks the certificate for this name (in its SAN).
      DEMD_HEALTH_CA: /run/secrets/demd_ca.pem
      DEMD_HEALTH_SERVER_NAME: localhost
    healthcheck:
      test: ["CMD", "/usr/local/bin/demd-health", "--quiet"]
      interval: 30s
      timeout: 5s
      retries: 3
      start_period: 20s
    # SIGTERM drains (health NOT_SERVING, running jobs checkpointed); give the checkpoints time.
    stop_signal: SIGTERM
    stop_grace_period: 5m
    restart: unless-stopped
    read_only: true
    tmpfs:
      - /tmp
    cap_drop:
      - ALL
    security_opt:
      - no-new-privileges:true
    # Token changes: rewrite deploy/secrets/demd_tokens in place (`cat new > demd_tokens`: a
    # bind mount keeps the old inode if an editor replaces the file), then
    # `podman kill -s HUP demd_demd_1` (docker compose: `docker compose kill -s HUP demd`).

volumes:
  demd-data: {}

secrets:
  demd_cert.pem:
    file: ./secrets/demd_cert.pem
  demd_key.pem:
    file: ./secrets/demd_key.pem
  demd_tokens:
    file: ./secrets/demd_tokens
  demd_ca.pem:
    file: ./secrets/demd_ca.pem
