# hawkmoth as a container, assembled from our own build (no base image, no registry):
#   cargo xtask image            # builds target/release/hawkmoth-server (the gRPC service alone: no
#                                # plotting, no report), gathers it and its shared libraries
#                                # into target/container/rootfs, and runs the build below
#   docker run -p 127.0.0.1:50051:50051 hawkmoth
FROM scratch
COPY rootfs/ /
# Not root: a numeric user needs no /etc/passwd in a scratch image.
USER 65532:65532
EXPOSE 50051
HEALTHCHECK --interval=2s --timeout=2s --start-period=1s --retries=3 CMD ["/hawkmoth-server", "health", "--addr", "127.0.0.1:50051"]
STOPSIGNAL SIGTERM
ENTRYPOINT ["/hawkmoth-server"]
CMD ["serve", "--addr", "0.0.0.0:50051"]
