# lidarcast-server image. Multi-stage on Debian 12: the build stage runs the project's own
# scripts/setup.sh and scripts/build.sh; the runtime stage holds the shared libraries, the binaries
# and the shipped model only, and runs as a non-root user.
#   docker build -t lidarcast .
#   docker run -p 50051:50051 -p 9464:9464 lidarcast
# Ports: 50051 gRPC (lidarcast.v1, grpc.health.v1, reflection), 9464 Prometheus /metrics.
# CUDA variant: --build-arg BASE_IMAGE=<a Debian 12 based image with a CUDA-enabled LibTorch>
#   --build-arg CMAKE_ARGS=-DCMAKE_PREFIX_PATH=/path/to/libtorch; CMake turns CUDA on when the
#   LibTorch it finds has it, and the server takes --device cuda.
ARG BASE_IMAGE=debian:12
FROM ${BASE_IMAGE} AS build
ARG CMAKE_ARGS=""
WORKDIR /src
COPY . .
RUN bash scripts/setup.sh \
 && BUILD_DIR=/src/build bash scripts/build.sh -DLIDARCAST_BUILD_TESTS=OFF \
      -DLIDARCAST_BUILD_BENCHMARKS=OFF ${CMAKE_ARGS} \
 && mkdir -p /out/bin /out/lib \
 && cp build/server/lidarcast-server build/client/lidarcast-client /out/bin/ \
 && ldd build/server/lidarcast-server build/client/lidarcast-client \
      | awk '/=> \// {print $3}' | sort -u | xargs -I{} cp -L {} /out/lib/

FROM ${BASE_IMAGE} AS runtime
COPY --from=build /out/bin/ /usr/local/bin/
COPY --from=build /out/lib/ /usr/local/lib/lidarcast/
COPY models/ /opt/lidarcast/models/
RUN echo /usr/local/lib/lidarcast > /etc/ld.so.conf.d/lidarcast.conf && ldconfig \
 && useradd --system --uid 10001 --no-create-home lidarcast
USER lidarcast
WORKDIR /opt/lidarcast
EXPOSE 50051 9464
HEALTHCHECK --interval=10s --timeout=5s --start-period=60s \
  CMD ["lidarcast-client", "--target", "127.0.0.1:50051", "--health"]
ENTRYPOINT ["lidarcast-server"]
CMD ["--model", "/opt/lidarcast/models/tcnet-town-64x512.lcm", "--address", "0.0.0.0:50051", \
     "--metrics_port", "9464"]
