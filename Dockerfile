# Vantage image: a build stage that builds and tests the project, and a small
# runtime stage with the binaries (the `vantage` CLI and the
# `vantage-recognition` and `vantage-session` servers, installed into
# /opt/vantage by `cmake --install`) and only the libraries they link.
#
#   docker build -t vantage .                      (Docker Hub base image)
#   podman build --network host --build-arg BASE_IMAGE=localhost/debian:bookworm -t vantage .
#   docker run --rm vantage objects list
#   docker run --rm -p 50051:50051 -p 9464:9464 -v vantage-cache:/root/.cache/vantage \
#       --entrypoint vantage-recognition vantage --listen 0.0.0.0:50051 --metrics-listen 0.0.0.0:9464
#   docker run --rm -p 50052:50052 -p 9092:9092 -v vantage-cache:/root/.cache/vantage \
#       --entrypoint vantage-session vantage --listen 0.0.0.0:50052 --metrics-listen 0.0.0.0:9092 \
#       --recognition RECOGNITION_HOST:50051
#
# With podman, `-v HOSTDIR:/ccache` on the build keeps rebuilds fast.
ARG BASE_IMAGE=debian:bookworm

FROM ${BASE_IMAGE} AS build
ENV DEBIAN_FRONTEND=noninteractive CCACHE_DIR=/ccache
COPY scripts/install-deps.sh /src/scripts/install-deps.sh
RUN /src/scripts/install-deps.sh && rm -rf /var/lib/apt/lists/*
COPY . /src
WORKDIR /src
RUN rm -rf build && scripts/build.sh -DCMAKE_INSTALL_PREFIX=/opt/vantage \
 && cmake --install build \
 && scripts/runtime-packages.sh /opt/vantage/bin/* > /opt/vantage/runtime-packages.txt \
 && cat /opt/vantage/runtime-packages.txt

FROM ${BASE_IMAGE} AS runtime
ENV DEBIAN_FRONTEND=noninteractive
COPY --from=build /opt/vantage /opt/vantage
RUN apt-get update -q && apt-get install -y -q --no-install-recommends $(cat /opt/vantage/runtime-packages.txt) \
 && rm -rf /var/lib/apt/lists/*
ENV PATH=/opt/vantage/bin:$PATH
# gRPC (--listen) and Prometheus /metrics (--metrics-listen) of vantage-recognition
# and vantage-session.
EXPOSE 50051 9464 50052 9092
ENTRYPOINT ["vantage"]
CMD ["--help"]
