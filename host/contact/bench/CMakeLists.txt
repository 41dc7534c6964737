# Benchmarks of the contact code (never run by ctest): a small harness that prints tables with
# baselines measured in the same run and writes the error-vs-run-time rows as CSV.
add_executable(hapticsim-contact-bench bench_contact.cpp)
target_link_libraries(hapticsim-contact-bench PRIVATE hapticsim_contact hapticsim_cli hapticsim_warnings)
