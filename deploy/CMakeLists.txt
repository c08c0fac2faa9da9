# deploy/'s tests: the container image built and run with podman, the Kubernetes manifests rendered
# and validated offline, the compose file checked. `make test` installs podman, debootstrap and the
# pinned Node packages (deploy/install-deps.sh, deploy/install-npm.sh).
configure_file(tests/containers.conf ${CMAKE_CURRENT_BINARY_DIR}/containers.conf COPYONLY)
add_test(NAME deploy_image COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tests/container_test.sh
         $<TARGET_FILE:serve_client> ${CMAKE_CURRENT_BINARY_DIR}/containers.conf)
# Cold (no base images, no layer or cache mount content): ~15 min on 2 shared cores; warm: ~1 min.
# COST: started first by `ctest -j`, so its minutes overlap the other tests instead of trailing them.
# Cold (fresh machine: debootstrap, apt in the build stage, a full compile) this takes 15-30 min.
set_tests_properties(deploy_image PROPERTIES TIMEOUT 3000 COST 10000)
add_test(NAME deploy_k8s COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tests/k8s_test.sh)
add_test(NAME deploy_compose COMMAND node ${CMAKE_CURRENT_SOURCE_DIR}/tests/check-compose.js ${CMAKE_CURRENT_SOURCE_DIR}/compose.yaml)
set_tests_properties(deploy_k8s deploy_compose PROPERTIES TIMEOUT 120)
