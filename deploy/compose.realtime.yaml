# The four loop services with SCHED_FIFO in their containers: an override of compose.yaml
# for the realtime clock (docs/deployment.md, "Realtime through the containers").
#
#   dockerd --cpu-rt-runtime=900000 ...      # the engine's realtime budget, µs per second
#   TELEOP_CLOCK=realtime docker compose -p teleop -f compose.yaml -f deploy/compose.realtime.yaml up
#
# On a kernel with realtime group scheduling (CONFIG_RT_GROUP_SCHED, as on this project's
# machines) a container gets FIFO time only from its own budget, cpu_rt_runtime µs in each
# second on each CPU, and the containers' budgets add up to at most the engine's. Four
# loops share 900 ms: 225 ms each. Without that kernel option only cap_add matters.
services:
  master-hw: &realtime
    cap_add: [SYS_NICE]
    cpu_rt_runtime: 225000
    cpu_rt_period: 1000000
  master: *realtime
  slave: *realtime
  slave-hw: *realtime
