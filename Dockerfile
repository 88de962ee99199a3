# lidarcast-server image. Multi-stage on Debian 12: the build stage installs only the packages the
# binaries build with (scripts/setup.sh --image) and builds lidarcast-server and lidarcast-client;
# the runtime stage, the same base image without its documentation and caches (slim-base), adds the
# shared libraries they load that the base lacks (never glibc or its loader), the two binaries and
# the shipped model, and runs as the non-root user 10001:10001. The build context is an allow-list (.dockerignore): no secret, host
# build tree or .git goes into it.
#   docker build -t lidarcast:0.1.0 .
#   buildah bud --format docker -t lidarcast:0.1.0 .   (OCI format, buildah's default, drops the
#                                                      HEALTHCHECK)
# tests/integration/container_test.sh builds and runs it without a registry (buildah, debootstrap).
# The default command serves TLS with client certificates (mTLS) and bearer tokens, from files
# mounted at /run/secrets/ (deploy/make-dev-secrets.sh makes development ones):
#   server.crt, server.key  the server's certificate (SAN "lidarcast"; client auth too, since the
#                           HEALTHCHECK presents it) and key
#   ca.crt                  the CA whose client certificates are accepted
#   tokens                  the --auth_tokens file
# Without them the server refuses to start. For example (docker compose: deploy/docker-compose.yml):
#   s=$PWD/deploy/secrets; docker run --read-only --tmpfs /tmp --cap-drop ALL \
#     --security-opt no-new-privileges -p 50051:50051 \
#     -v $s/server.crt:/run/secrets/server.crt:ro -v $s/server.key:/run/secrets/server.key:ro \
#     -v $s/ca.crt:/run/secrets/ca.crt:ro -v $s/tokens:/run/secrets/tokens:ro lidarcast:0.1.0
# Arguments after the image name replace the whole default command (the entrypoint is
# lidarcast-server), so plaintext is an explicit choice: `docker run ... lidarcast:0.1.0
# --model /opt/lidarcast/models/fusion-hdl64e-64x2048.lcm` serves without TLS or tokens.
# Ports: 50051 gRPC (lidarcast.v1, grpc.health.v1, reflection), 9464 Prometheus /metrics (plain
# HTTP: publish it only to the monitoring network).
# CUDA variant: --build-arg BASE_IMAGE=<a Debian 12 based image with a CUDA-enabled LibTorch>
#   --build-arg CMAKE_ARGS=-DCMAKE_PREFIX_PATH=/path/to/libtorch, tagged lidarcast:0.1.0-cuda;
#   CMake turns CUDA on when the LibTorch it finds has it, and the server takes --device cuda.
ARG BASE_IMAGE=debian:12
FROM ${BASE_IMAGE} AS build
ARG CMAKE_ARGS=""
WORKDIR /src
# What the base image holds already: the runtime stage starts from the same image, so its libraries
# (glibc and its loader among them) are never copied over it.
RUN dpkg-query -W -f='${Package}\n' | sort > /base-packages
COPY . .
# Only the packages the two binaries build with (not the test toolset), and only the two targets.
RUN bash scripts/setup.sh --image \
 && cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DLIDARCAST_BUILD_TESTS=OFF \
      -DLIDARCAST_BUILD_BENCHMARKS=OFF ${CMAKE_ARGS} \
 && cmake --build build --target lidarcast-server lidarcast-client --parallel "$(nproc)" \
 && mkdir -p /out/bin /out/lib \
 && cp build/server/lidarcast-server build/client/lidarcast-client /out/bin/ \
 && strip /out/bin/*
# The shared libraries the binaries load, from Debian's packages, less those the base image has.
# Installing the packages by name instead would bring about 800 MB: LibTorch 1.13's packages
# depend on OpenCV, FFmpeg, GDAL and Qt with their data files and plugins.
RUN for lib in $(ldd /out/bin/* | awk '/=> \// {print $3}' | sort -u); do \
      file=$(realpath "$lib"); \
      pkg=$( (dpkg -S "$file" 2>/dev/null || dpkg -S "${file#/usr}") | head -1 | cut -d: -f1); \
      if ! grep -qx "$pkg" /base-packages; then \
        cp "$file" "/out/lib/$(basename "$lib")" && echo "$pkg" >> /out/lib-packages; fi; \
    done \
 && sort -u -o /out/lib-packages /out/lib-packages && du -sh /out/lib

# The base image less what nothing runs: documentation, manual pages, translations, lintian
# overrides, apt's caches and lists (what debian:12-slim drops, and the package lists). One layer:
# files deleted in a later layer would still be pulled.
FROM ${BASE_IMAGE} AS slim-base
RUN rm -rf /usr/share/doc/* /usr/share/man/* /usr/share/info/* /usr/share/locale/* \
      /usr/share/lintian /usr/share/linda /var/cache/apt/* /var/cache/debconf/*-old \
      /var/lib/apt/lists/* /var/log/*

FROM scratch AS runtime
COPY --from=slim-base / /
ENV PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin
COPY --from=build /out/bin/ /usr/local/bin/
COPY --from=build /out/lib/ /usr/local/lib/lidarcast/
COPY --from=build /out/lib-packages /usr/local/lib/lidarcast/PACKAGES
COPY models/fusion-hdl64e-64x2048.lcm /opt/lidarcast/models/
RUN echo /usr/local/lib/lidarcast > /etc/ld.so.conf.d/lidarcast.conf && ldconfig \
 && groupadd --system --gid 10001 lidarcast \
 && useradd --system --uid 10001 --gid 10001 --no-create-home --home-dir /nonexistent \
      --shell /usr/sbin/nologin lidarcast
# Numeric, so that Kubernetes' runAsNonRoot can check it without reading /etc/passwd.
USER 10001:10001
WORKDIR /opt/lidarcast
EXPOSE 50051 9464
# Over mTLS with the server's own certificate when it is mounted; plaintext otherwise (only a
# command without TLS runs without it).
HEALTHCHECK --interval=10s --timeout=5s --start-period=60s \
  CMD if [ -r /run/secrets/server.crt ]; then \
        exec lidarcast-client --target 127.0.0.1:50051 --health --tls_server_name lidarcast \
          --tls_ca /run/secrets/ca.crt --tls_cert /run/secrets/server.crt \
          --tls_key /run/secrets/server.key; \
      else exec lidarcast-client --target 127.0.0.1:50051 --health; fi
ENTRYPOINT ["lidarcast-server"]
CMD ["--model=/opt/lidarcast/models/fusion-hdl64e-64x2048.lcm", "--address=0.0.0.0:50051", \
     "--metrics_port=9464", "--tls_cert=/run/secrets/server.crt", \
     "--tls_key=/run/secrets/server.key", "--tls_client_ca=/run/secrets/ca.crt", \
     "--auth_tokens=/run/secrets/tokens"]
