# shrinkrl container image (Debian 12). Targets:
#   runtime (default)  build from source in a Debian 12 stage, then a slim
#                      image with only the runtime libraries, the binaries
#                      and the task model files:
#                        docker build -f deploy/Dockerfile -t shrinkrl .
#   runtime-prebuilt   the same slim image from binaries already built on a
#                      Debian 12 host, staged by `cmake --install BUILD
#                      --prefix CONTEXT/stage` (tests/deploy/compose_test.sh)
# BASE names the Debian 12 image; the deploy test builds it locally with
# debootstrap because no registry is reachable there.
ARG BASE=docker.io/library/debian:bookworm-slim

FROM ${BASE} AS runtime-base
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
      libgrpc++1.51 libprotobuf32 libabsl20220623 libmujoco2.2.2 \
      libopenblas0-pthread libegl1 \
 && rm -rf /var/lib/apt/lists/*
# uid 999, fixed: deploy/stack.yaml gives the Swarm secrets to it and
# deploy/k8s/learner.yaml's fsGroup is the same number.
RUN useradd --system --uid 999 --create-home --home-dir /home/shrinkrl shrinkrl \
 && mkdir -p /runs && chown shrinkrl /runs
WORKDIR /runs
VOLUME /runs

FROM ${BASE} AS build
COPY deploy/install-deps.sh /src/deploy/install-deps.sh
RUN /src/deploy/install-deps.sh build && rm -rf /var/lib/apt/lists/*
COPY . /src
RUN cmake -S /src -B /build -DCMAKE_BUILD_TYPE=Release \
      -DSHRINKRL_BUILD_TESTS=OFF -DSHRINKRL_BUILD_BENCH=OFF -DSHRINKRL_PYTHON=OFF \
 && cmake --build /build -j"$(nproc)" \
      --target shrinkrl shrinkrl-learner shrinkrl-actor shrinkrl-model-server \
 && cmake --install /build --prefix /opt/shrinkrl

FROM runtime-base AS runtime-prebuilt
COPY stage/ /usr/local/
USER shrinkrl
CMD ["shrinkrl", "--help"]

FROM runtime-base AS runtime
COPY --from=build /opt/shrinkrl/ /usr/local/
USER shrinkrl
CMD ["shrinkrl", "--help"]
