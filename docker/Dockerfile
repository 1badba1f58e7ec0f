# gsh-fem on the official dolfinx image (dolfinx >= 0.10 with PETSc, MUMPS, MPICH already
# installed). dev.sh sees that dolfinx and builds .venv/ on top of it (system site packages),
# without the PyPI wheel.
#
#   docker build -f docker/Dockerfile -t gsh-fem .
#   docker run --rm gsh-fem                      # the test suite (./dev.sh test)
#   docker run --rm -v $PWD/results:/gsh-fem/results gsh-fem ./dev.sh demo
#
# Debian sid ships python3-dolfinx >= 0.10 too (0.11, built on OpenMPI): build with
#   --build-arg BASE=debian:sid --build-arg APT_EXTRA="python3-dolfinx python3-venv"
# (no mpich: sid's dolfinx, PETSc and mpi4py are linked to OpenMPI, whose mpirun they bring).
# Without Docker: docker/debian_sid.sh (a sid root fs with mmdebstrap, the same two commands).
ARG BASE=dolfinx/dolfinx:v0.10.0
FROM ${BASE}
ARG APT_EXTRA=""
# OpenMPI's mpirun refuses to run as root (the container's user) without these; MPICH (the
# official image) ignores them
ENV OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
# gmsh and VTK (pyvista) wheels need a few X/GL client libraries, even off-screen
RUN apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
        libglu1-mesa libxcursor1 libxft2 libxinerama1 libgl1 libegl1 libxrender1 gcc git ${APT_EXTRA} \
    && rm -rf /var/lib/apt/lists/*
WORKDIR /gsh-fem
COPY . /gsh-fem
RUN ./dev.sh setup
CMD ["./dev.sh", "test"]
