add_subdirectory(core)
add_subdirectory(motion)
add_subdirectory(fit)
add_subdirectory(server)
add_subdirectory(wire)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/conformance/CMakeLists.txt)
  add_subdirectory(conformance)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/reliability/CMakeLists.txt)
  add_subdirectory(reliability)
endif()

# The Kubernetes manifests against the API's own schemas (kubeconform; see
# docker/k8s/validate.sh), and a self-test that broken variants are rejected.
add_test(NAME deploy.k8s_manifests COMMAND ${PROJECT_SOURCE_DIR}/docker/k8s/validate.sh)
set_tests_properties(deploy.k8s_manifests PROPERTIES LABELS deploy TIMEOUT 900)

# The Grafana dashboard (docker/grafana/): well-formed JSON and model, every
# variable defined. tests/server/test_prometheus.py also runs each of its
# queries through a real Prometheus scraping a real server.
add_test(NAME deploy.grafana_dashboard
  COMMAND ${JOINTLIMITS_PYTHON3} ${PROJECT_SOURCE_DIR}/docker/grafana/check_dashboard.py)
set_tests_properties(deploy.grafana_dashboard PROPERTIES LABELS deploy TIMEOUT 60)
