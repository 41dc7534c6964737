# The QEMU image's bench scenarios (`cycles`, `trace`): the cycle harness (cycle_bench.*), the core's tick behind
# the app's ContactEngine on generated test sheets (core_engine.*) and the spring-sweep stand-in
# (spring_sweep_engine.*). Object library, linked into the QEMU image; it prints over that image's semihosting
# console and times with the Cortex-M SysTick (board/qemu-mps2-an386/semihosting.hpp, board/cortex_m/cortex_m.hpp).
add_library(hapticsim_fw_bench OBJECT core_engine.cpp cycle_bench.cpp spring_sweep_engine.cpp)
target_include_directories(hapticsim_fw_bench PUBLIC ${PROJECT_SOURCE_DIR}/firmware
                           PRIVATE ${PROJECT_SOURCE_DIR}/firmware/board)
target_link_libraries(hapticsim_fw_bench PUBLIC hapticsim_fw_app hapticsim_core PRIVATE hapticsim_warnings)
