# syntax=docker/dockerfile:1
# demd in a container: a Debian 12 builder stage compiles and installs the project, the runtime stage
# holds only its shared libraries, a non-root user, a data volume and a gRPC health check.
# The build context is the repository root:
#
#   podman build --format docker -f deploy/Dockerfile --ignorefile deploy/Dockerfile.dockerignore \
#     -t demd:0.1.0 .      # --format docker: the OCI image format has no HEALTHCHECK (podman drops it)
#   docker build -f deploy/Dockerfile -t demd:0.1.0 .     # BuildKit reads deploy/Dockerfile.dockerignore
#
# Build arguments:
#   BASE_IMAGE       Debian 12 image of both stages (default docker.io/library/debian:bookworm-slim;
#                    an offline site can import its own, deploy/README.md, "Building without a registry")
#   DEM_ISA          x86-64-v3 (default, AVX2+FMA, the fast build) or baseline (any x86-64 CPU)
#   DEM_GIT_COMMIT   commit that `demd --version` reports (the context has no .git); e.g.
#                    --build-arg DEM_GIT_COMMIT=$(git rev-parse --short=12 HEAD)
#   BUILD_JOBS       parallel compile jobs (default: all CPUs of the builder)
#
# Running (TLS and tokens are required off loopback; see deploy/compose.yaml and deploy/README.md):
#   podman run -d --name demd -p 50051:50051 -v demd-data:/var/lib/demd \
#     -v ./secrets:/run/secrets:ro demd:0.1.0
# A local trial without TLS (never on a shared network):
#   podman run --rm -p 127.0.0.1:50051:50051 demd:0.1.0 serve --listen 0.0.0.0:50051 \
#     --data-dir /var/lib/demd --insecure
ARG BASE_IMAGE=docker.io/library/debian:bookworm-slim

# ---------------------------------------------------------------------------------------------
FROM ${BASE_IMAGE} AS build
ARG DEBIAN_FRONTEND=noninteractive
RUN apt-get update \
 && apt-get install -y --no-install-recommends \
      build-essential cmake ninja-build pkg-config \
      libgrpc++-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler \
      libeigen3-dev libhdf5-dev libspdlog-dev libfmt-dev libsqlite3-dev libcli11-dev libssl-dev \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY . .
# Only the three programs are compiled (not bench/ nor the Python client's stubs); `cmake --install`
# then writes them, demctl's bash completion, the plot scripts and the systemd unit.
ARG DEM_ISA=x86-64-v3
ARG DEM_GIT_COMMIT=unknown
ARG BUILD_JOBS=
RUN cmake -S . -B /build -G Ninja -DCMAKE_BUILD_TYPE=Release -DBUILD_TESTING=OFF \
      -DCMAKE_INSTALL_PREFIX=/usr/local -DDEM_ISA=${DEM_ISA} -DDEM_GIT_COMMIT=${DEM_GIT_COMMIT} \
 && cmake --build /build --target demd demctl demd-health ${BUILD_JOBS:+--parallel ${BUILD_JOBS}} \
 && DESTDIR=/out cmake --install /build --strip \
 && /out/usr/local/bin/demd --version

# ---------------------------------------------------------------------------------------------
FROM ${BASE_IMAGE} AS runtime
ARG DEBIAN_FRONTEND=noninteractive
# The shared libraries of demd, demctl and demd-health (readelf -d NEEDED, mapped with dpkg -S);
# libssl3 provides libcrypto.so.3; libgomp1 is OpenMP. Nothing else (no compiler, no python).
RUN apt-get update \
 && apt-get install -y --no-install-recommends \
      libgrpc++1.51 libgrpc29 libprotobuf32 libabsl20220623 \
      libhdf5-103-1 libhdf5-hl-100 libspdlog1.10 libfmt9 libsqlite3-0 libssl3 libgomp1 \
 && rm -rf /var/lib/apt/lists/* \
 && groupadd --system --gid 10001 demd \
 && useradd --system --uid 10001 --gid demd --home-dir /var/lib/demd --no-create-home \
      --shell /usr/sbin/nologin demd \
 && install -d -o demd -g demd -m 0750 /var/lib/demd
COPY --from=build /out/usr/local/ /usr/local/
# demd's result, checkpoint and job store; survives container replacement.
VOLUME ["/var/lib/demd"]
USER 10001:10001
WORKDIR /var/lib/demd
EXPOSE 50051
# The probe dials the server inside the container; it needs no token. With TLS it checks the server
# certificate against the CA; DEMD_HEALTH_SERVER_NAME is a name the certificate carries (its
# subjectAltName), since the probe connects to 127.0.0.1. An --insecure trial: set
# DEMD_HEALTH_CA= (empty) so the probe speaks plaintext.
ENV DEMD_HEALTH_ADDR=127.0.0.1:50051 \
    DEMD_HEALTH_CA=/run/secrets/demd_ca.pem \
    DEMD_HEALTH_SERVER_NAME=localhost \
    DEMD_HEALTH_TIMEOUT=3
# NOT_SERVING (exit 1) during the SIGTERM drain, so an orchestrator stops routing to it.
HEALTHCHECK --interval=30s --timeout=5s --start-period=20s --retries=3 \
  CMD ["/usr/local/bin/demd-health", "--quiet"]
# SIGTERM drains: health goes NOT_SERVING, running jobs are checkpointed at the step they reached;
# give it time (docker/podman stop -t 120, compose stop_grace_period).
STOPSIGNAL SIGTERM
ENTRYPOINT ["/usr/local/bin/demd"]
CMD ["serve", "--listen", "0.0.0.0:50051", "--data-dir", "/var/lib/demd", \
     "--tls-cert", "/run/secrets/demd_cert.pem", "--tls-key", "/run/secrets/demd_key.pem", \
     "--tokens", "/run/secrets/demd_tokens"]
