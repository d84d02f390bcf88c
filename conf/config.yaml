# guidepipe's root config. Every group below is validated against guidepipe/config.py.
defaults:
  # the typed schema, registered by guidepipe.config.register_configs(), which the Hydra plugin in
  # hydra_plugins/guidepipe_schema calls when Hydra starts; guidepipe.cli.compose("train", ["model=bc"])
  # also checks ranges
  - guidepipe_schema
  - env: paper
  - env@collect_env: recordings  # scripted games on the recordings' maps (DESIGN.md; README)
  - human: epsilon_follow  # the human the agents are evaluated against (human=noisy: a robustness test)
  - human@collect_human: epsilon_follow  # the human of the collected games (human@collect_human=noisy)
  - agent: default
  - collect: scripted
  - repr: lidar
  - preprocess: default
  - model: afbc
  - train: default
  - evaluate: default
  - report: default
  - pipeline: default
  - tracking: mlflow
  - paths: default
  - experiment: null
  - _self_

stage: ???
seed: 0  # the top-level seed=N seeds the data, the split and the training: collect, preprocess, train (evaluate.seed stays fixed: the same games)

hydra:
  callbacks:
    mlflow_parent:  # one MLflow parent run per multirun, a child per job (guidepipe/tracking.py)
      _target_: guidepipe.tracking.MultirunParent
  run:
    dir: ${path:${paths.root},${paths.outputs}}/runs/${stage}/${now:%Y-%m-%d_%H-%M-%S}-${pid:}  # pid: runs started in the same second must not share a dir (their checkpoints would mix)
  sweep:
    dir: ${path:${paths.root},${paths.outputs}}/multirun/${stage}/${now:%Y-%m-%d_%H-%M-%S}-${pid:}  # the launching process's pid, cached (joblib's workers see the same dir)
    subdir: ${hydra.job.num}
  job:
    chdir: false
  job_logging:
    loggers:
      torch._subclasses.fake_tensor:  # its cache statistics, logged at exit: lines after the interrupt note
        level: WARNING
