# What committed runs reached, for the summary a training run ends with (ttt_mc.training.summary): each entry is
# the row with `frames` env steps of docs/results/<source>/metrics.csv (success_rate and episode_return over the
# last 200 training episodes), for a run of `task` and `method` at `scale=preset`; `differs` says how that run
# differs from a plain run of the preset. tests/test_summary.py checks every entry against its CSV and config.
# scale=cpu, 120 iterations: the main job's budget
- {task: franka_reach, method: oracle, preset: cpu, frames: 122880, success_rate: 0.375, episode_return: 124.197, source: pixel_attempts/oracle_cpu400, differs: its cosine learning rate stretched over 400 iterations}
- {task: franka_reach, method: mvp, preset: cpu, frames: 122880, success_rate: 0.0, episode_return: 41.787, source: "cpu_preset_encoder35/method=mvp,seed=0,task=franka_reach", differs: the 35-photo encoder packaged before}
- {task: franka_reach, method: ttt, preset: cpu, frames: 122880, success_rate: 0.005, episode_return: 39.370, source: "cpu_preset_encoder71/method=ttt,seed=0,task=franka_reach"}
# scale=cpu_long, 400 iterations
- {task: franka_reach, method: oracle, preset: cpu_long, frames: 1638400, success_rate: 1.0, episode_return: 269.581, source: pixel_cpu_long/oracle_s0}
- {task: franka_reach, method: mvp, preset: cpu_long, frames: 1638400, success_rate: 0.795, episode_return: 162.012, source: "encoder71_reach/method=mvp,seed=0,task=franka_reach"}
- {task: franka_reach, method: ttt, preset: cpu_long, frames: 1638400, success_rate: 0.76, episode_return: 168.716, source: "encoder71_reach/method=ttt,seed=0,task=franka_reach"}
- {task: franka_reach, method: ttt_adam_anchor, preset: cpu_long, frames: 1638400, success_rate: 0.83, episode_return: 166.590, source: "encoder71_reach/method=ttt_adam_anchor,seed=0,task=franka_reach"}
# scale=cpu_long scale.iterations=1000: PixMC's Reach budget, +experiment=encoder71_reach_4m
- {task: franka_reach, method: mvp, preset: cpu_long, frames: 4096000, success_rate: 0.945, episode_return: 233.524, source: "encoder71_reach_4m/method=mvp,seed=0,task=franka_reach"}
# scale=cpu_long scale.iterations=250: the runs of +experiment=cpu_reach
- {task: franka_reach, method: oracle, preset: cpu_long, frames: 1024000, success_rate: 0.99, episode_return: 230.222, source: pixel_cpu_long/oracle_s0, differs: its cosine learning rate over 400 iterations}
- {task: franka_reach, method: mvp, preset: cpu_long, frames: 1024000, success_rate: 0.03, episode_return: 64.219, source: "cpu_reach_encoder35/method=mvp,seed=0,task=franka_reach"}
- {task: franka_reach, method: ttt, preset: cpu_long, frames: 1024000, success_rate: 0.055, episode_return: 62.697, source: "cpu_reach_encoder35/method=ttt,seed=0,task=franka_reach"}
# scale=paper: the oracle at each task's PixMC budget
- {task: franka_reach, method: oracle, preset: paper, frames: 4096000, success_rate: 0.995, episode_return: 293.329, source: oracle/franka_reach_s0}
- {task: kuka_reach, method: oracle, preset: paper, frames: 4096000, success_rate: 1.0, episode_return: 267.121, source: oracle/kuka_reach_s0}
- {task: franka_cabinet, method: oracle, preset: paper, frames: 8192000, success_rate: 0.995, episode_return: 3697.425, source: oracle/franka_cabinet_s0}
- {task: kuka_cabinet, method: oracle, preset: paper, frames: 8192000, success_rate: 1.0, episode_return: 2423.373, source: oracle/kuka_cabinet_s0}
- {task: franka_pick, method: oracle, preset: paper, frames: 16384000, success_rate: 0.97, episode_return: 15045.056, source: oracle/franka_pick_s0}
- {task: kuka_pick, method: oracle, preset: paper, frames: 16384000, success_rate: 0.98, episode_return: 14795.865, source: oracle/kuka_pick_s0}
- {task: franka_move, method: oracle, preset: paper, frames: 16384000, success_rate: 0.995, episode_return: 12892.211, source: oracle/franka_move_s0}
- {task: kuka_move, method: oracle, preset: paper, frames: 16384000, success_rate: 1.0, episode_return: 11037.163, source: oracle/kuka_move_s0}
