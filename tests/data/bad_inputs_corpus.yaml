# The bad-input corpus: every case is one real process of one tool (tests/test_bad_inputs_corpus.py).
# Each must end with exit 2, exactly one line on stderr that holds `names` (the field or file
# at fault), no traceback, no hang, and the case's folder exactly as it was.
#
#   id       a unique name
#   tool     swarmlab (python -m swarmlab, run with experiment=smoke first unless bare: true),
#            evaluate, animate, viewer, report, plots, archive (python -m swarmlab.tools.<tool>)
#   args     the command line, split as a shell splits it; {tmp} is the case's folder (also the
#            working directory), {run} a copy of a finished symbolic run in it ({tmp}/run),
#            {seven} the authors' 7-neuron network
#   names    what the one stderr line must hold
#   files    files written into the case's folder first (path: text)
#   links    symbolic links made there first (path: target)
#   plugins  modules of tests/data/bad_plugins/ copied into the case's ./plugins/
#   env      extra environment variables ({tmp} replaced)

# ---------------------------------------------------------------- launcher and sweeper settings
- {id: joblib_n_jobs_zero, args: "-m hydra/launcher=joblib hydra.launcher.n_jobs=0 seed=1,2", names: hydra.launcher.n_jobs}
- {id: joblib_n_jobs_text, args: "-m hydra/launcher=joblib hydra.launcher.n_jobs=many seed=1,2", names: hydra.launcher.n_jobs}
- {id: joblib_n_jobs_float, args: "-m hydra/launcher=joblib hydra.launcher.n_jobs=1.5 seed=1,2", names: hydra.launcher.n_jobs}
- {id: joblib_backend_unknown, args: "-m hydra/launcher=joblib hydra.launcher.backend=nope seed=1,2", names: hydra.launcher.backend}
- {id: joblib_prefer_unknown, args: "-m hydra/launcher=joblib hydra.launcher.prefer=sometimes seed=1,2", names: hydra.launcher.prefer}
- {id: joblib_pre_dispatch_bad, args: "-m hydra/launcher=joblib hydra.launcher.pre_dispatch=0 seed=1,2", names: hydra.launcher.pre_dispatch}
- {id: joblib_batch_size_zero, args: "-m hydra/launcher=joblib hydra.launcher.batch_size=0 seed=1,2", names: hydra.launcher.batch_size}
- {id: joblib_unknown_key, args: "-m hydra/launcher=joblib +hydra.launcher.workers=2 seed=1,2", names: hydra.launcher.workers}
- {id: submitit_timeout_zero, args: "-m hydra/launcher=submitit_local hydra.launcher.timeout_min=0 seed=1,2", names: hydra.launcher.timeout_min}
- {id: submitit_timeout_negative, args: "-m hydra/launcher=submitit_local hydra.launcher.timeout_min=-5 seed=1,2", names: hydra.launcher.timeout_min}
- {id: submitit_timeout_text, args: "-m hydra/launcher=submitit_local hydra.launcher.timeout_min=soon seed=1,2", names: hydra.launcher.timeout_min}
- {id: submitit_cpus_zero, args: "-m hydra/launcher=submitit_local hydra.launcher.cpus_per_task=0 seed=1,2", names: hydra.launcher.cpus_per_task}
- {id: submitit_tasks_zero, args: "-m hydra/launcher=submitit_local hydra.launcher.tasks_per_node=0 seed=1,2", names: hydra.launcher.tasks_per_node}
- {id: submitit_nodes_zero, args: "-m hydra/launcher=submitit_local hydra.launcher.nodes=0 seed=1,2", names: hydra.launcher.nodes}
- {id: submitit_mem_negative, args: "-m hydra/launcher=submitit_local hydra.launcher.mem_gb=-1 seed=1,2", names: hydra.launcher.mem_gb}
- {id: slurm_without_slurm, args: "-m hydra/launcher=slurm seed=1,2", names: hydra/launcher=slurm}
- {id: submitit_slurm_without_slurm, args: "-m hydra/launcher=submitit_slurm seed=1,2", names: hydra/launcher=submitit_slurm}
- {id: slurm_timeout_zero, args: "-m hydra/launcher=slurm hydra.launcher.timeout_min=0 seed=1,2", names: hydra.launcher.timeout_min}
- {id: slurm_array_parallelism_zero, args: "-m hydra/launcher=slurm hydra.launcher.array_parallelism=0 seed=1,2", names: hydra.launcher.array_parallelism}
- {id: launcher_without_multirun, args: "hydra/launcher=joblib hydra.launcher.n_jobs=0", names: hydra.launcher.n_jobs}
- {id: optuna_n_trials_zero, args: "-m hydra/sweeper=optuna hydra.sweeper.n_trials=0 seed=1,2", names: hydra.sweeper.n_trials}
- {id: optuna_n_trials_negative, args: "-m hydra/sweeper=optuna hydra.sweeper.n_trials=-3 seed=1,2", names: hydra.sweeper.n_trials}
- {id: optuna_n_jobs_zero, args: "-m hydra/sweeper=optuna hydra.sweeper.n_jobs=0 seed=1,2", names: hydra.sweeper.n_jobs}
- {id: optuna_direction_wrong, args: "-m hydra/sweeper=optuna hydra.sweeper.direction=sideways seed=1,2", names: hydra.sweeper.direction}
- {id: optuna_direction_list_wrong, args: "-m hydra/sweeper=optuna hydra.sweeper.direction=[maximize,up] seed=1,2", names: hydra.sweeper.direction}
- {id: optuna_choice_middle_bad, args: "-m hydra/sweeper=optuna hydra.sweeper.n_trials=2 world.n_agents=choice(10,0,12)", names: world.n_agents}
- {id: optuna_choice_middle_unknown_group, args: "-m hydra/sweeper=optuna hydra.sweeper.n_trials=2 controller=choice(symbolic,nope,symbolic)", names: controller=nope}
- {id: optuna_interval_reversed, args: "-m hydra/sweeper=optuna hydra.sweeper.n_trials=2 optimizer.sigma0=interval(0.5,0.1)", names: optimizer.sigma0}
- {id: optuna_range_middle_bad, args: "-m hydra/sweeper=optuna hydra.sweeper.n_trials=2 world.n_agents=choice(10,1,12)", names: world.n_agents}
- {id: optuna_interval_outside, args: "-m hydra/sweeper=optuna hydra.sweeper.n_trials=2 controller.rounding=interval(0.1,5)", names: controller.rounding}
- {id: sweeper_unknown, args: "-m hydra/sweeper=nope seed=1,2", names: hydra/sweeper}
- {id: launcher_unknown, args: "-m hydra/launcher=nowhere seed=1,2", names: hydra/launcher}
- {id: sweep_middle_value_bad, args: "-m world.n_agents=10,0,12", names: world.n_agents}
- {id: sweep_middle_group_bad, args: "-m controller=symbolic,nope,symbolic", names: controller=nope}
- {id: sweep_glob_nothing, args: "-m controller=glob(zz*)", names: "glob(zz*)"}
- {id: sweep_glob_nothing_top, args: "-m fitness=glob(nothing_*)", names: "glob(nothing_*)"}
- {id: sweep_range_empty, args: "-m seed=range(0)", names: seed=range(0)}
- {id: sweep_range_reversed, args: "-m seed=range(5,2)", names: "seed=range(5,2)"}
- {id: sweep_range_step_zero, args: "-m seed=range(0,4,0)", names: seed}
- {id: sweep_empty_list, args: "-m seed=[]", names: seed}
- {id: sweep_constant_subdir, args: "-m seed=1,2 hydra.sweep.subdir=same", names: hydra.sweep.subdir}
- {id: sweep_empty_subdir, args: "-m seed=1,2 hydra.sweep.subdir=''", names: hydra.sweep.subdir}
- {id: sweep_subdir_job_name, args: "-m seed=1,2 hydra.sweep.subdir=${hydra.job.name}", names: hydra.sweep.subdir}
- {id: sweep_dir_under_file, args: "-m seed=1,2 hydra.sweep.dir={tmp}/file/sweep", names: hydra.sweep.dir, files: {file: x}}
- {id: sweep_dir_dangling, args: "-m seed=1,2 hydra.sweep.dir={tmp}/gone/sweep", names: hydra.sweep.dir, links: {gone: "{tmp}/nothing"}}
- {id: sweep_without_multirun, args: "seed=1,2", names: "seed=1,2"}
- {id: sweep_interval_basic, args: "-m optimizer.sigma0=interval(0.1,0.2)", names: optimizer.sigma0}
- {id: sweep_second_job_bad, args: "-m seed=1,-2", names: seed}
- {id: sweep_epochs_bad, args: "-m epochs=2,0", names: epochs}
- {id: sweep_two_keys_bad, args: "-m seed=1,2 world.n_agents=10,abc", names: world.n_agents}
- {id: sweep_preset_unknown, args: "-m experiment=smoke,nope", names: experiment=nope, bare: true}

# ---------------------------------------------------------------- values that would finish with garbage
- {id: rounding_tiny, args: "controller.rounding=1e-320", names: controller.rounding}
- {id: rounding_subnormal, args: "controller.rounding=5e-310", names: controller.rounding}
- {id: rounding_negative_zero_text, args: "controller.rounding=-1e-300", names: controller.rounding}
- {id: eons_penalty_huge, args: "controller=snn optimizer=eons optimizer.penalty=[1e308,1e308]", names: optimizer.penalty}
- {id: eons_penalty_inf, args: "controller=snn optimizer=eons optimizer.penalty=[inf,0]", names: optimizer.penalty}
- {id: eons_penalty_nan, args: "controller=snn optimizer=eons optimizer.penalty=[0,nan]", names: optimizer.penalty}
- {id: eons_penalty_negative, args: "controller=snn optimizer=eons optimizer.penalty=[-1,0]", names: optimizer.penalty}
- {id: eons_penalty_text, args: "controller=snn optimizer=eons optimizer.penalty=[a,b]", names: optimizer.penalty}
- {id: cmaes_lower_below_zero, args: "optimizer.lower=-0.5", names: optimizer.lower}
- {id: cmaes_upper_above_one, args: "optimizer.upper=1.5", names: optimizer.upper}
- {id: cmaes_bounds_far_out, args: "optimizer.lower=-100 optimizer.upper=100", names: optimizer.lower}
- {id: cmaes_bounds_reversed, args: "optimizer.lower=0.8 optimizer.upper=0.2", names: optimizer.lower}
- {id: cmaes_x0_outside_bounds, args: "optimizer.lower=0.2 optimizer.upper=0.4 optimizer.x0=0.9", names: optimizer.x0}
- {id: cmaes_sigma_nan, args: "optimizer.sigma0=nan", names: optimizer.sigma0}
- {id: plugin_fitness_nan, args: "fitness=nan_fitness", names: nan_fitness, plugins: [bad_fitness]}
- {id: plugin_fitness_inf, args: "fitness=inf_fitness", names: inf_fitness, plugins: [bad_fitness]}
- {id: plugin_fitness_wrong_shape, args: "fitness=wrong_shape", names: wrong_shape, plugins: [bad_fitness]}

# ---------------------------------------------------------------- late failures checked in preflight
- {id: max_episodes_below_epoch, args: "max_episodes=3", names: max_episodes}
- {id: max_episodes_one, args: "max_episodes=1 optimizer.popsize=10", names: max_episodes}
- {id: max_episodes_negative, args: "max_episodes=-1", names: max_episodes}
- {id: max_episodes_text, args: "max_episodes=lots", names: max_episodes}
- {id: max_episodes_eons, args: "controller=snn optimizer=eons optimizer.population_size=10 max_episodes=5", names: max_episodes}
- {id: artifact_location_bogus_scheme, args: "+reporter=mlflow reporter.mlflow.artifact_location=nope://bucket/x reporter.mlflow.tracking_uri=sqlite:///{tmp}/m.db", names: reporter.mlflow.artifact_location}
- {id: artifact_location_dangling, args: "+reporter=mlflow reporter.mlflow.artifact_location={tmp}/gone/art reporter.mlflow.tracking_uri=sqlite:///{tmp}/m.db", names: reporter.mlflow.artifact_location, links: {gone: "{tmp}/nothing"}}
- {id: artifact_location_proc, args: "+reporter=mlflow reporter.mlflow.artifact_location=/proc/swarmlab_art reporter.mlflow.tracking_uri=sqlite:///{tmp}/m.db", names: reporter.mlflow.artifact_location}
- {id: artifact_location_a_file, args: "+reporter=mlflow reporter.mlflow.artifact_location={tmp}/file reporter.mlflow.tracking_uri=sqlite:///{tmp}/m.db", names: reporter.mlflow.artifact_location, files: {file: x}}
- {id: artifact_location_uri_under_file, args: "+reporter=mlflow reporter.mlflow.artifact_location=file://{tmp}/file/art reporter.mlflow.tracking_uri=sqlite:///{tmp}/m.db", names: reporter.mlflow.artifact_location, files: {file: x}}
- {id: test_set_huge, args: "spawns.test=1..5000000", names: spawns.test}
- {id: validation_huge, args: "spawns.validation=1000..9000000", names: spawns.validation}

# ---------------------------------------------------------------- tracking stores
- {id: store_not_mlflow, args: "+reporter=mlflow reporter.mlflow.tracking_uri=sqlite:///{tmp}/other.db", names: other.db, sqlite: other.db}
- {id: store_not_mlflow_env, args: "+reporter=mlflow", names: other.db, sqlite: other.db, env: {MLFLOW_TRACKING_URI: "sqlite:///{tmp}/other.db"}}
- {id: store_memory, args: "+reporter=mlflow reporter.mlflow.tracking_uri=sqlite:///:memory:", names: reporter.mlflow.tracking_uri}
- {id: store_memory_env, args: "+reporter=mlflow", names: MLFLOW_TRACKING_URI, env: {MLFLOW_TRACKING_URI: "sqlite:///:memory:"}}
- {id: store_dangling_symlink, args: "+reporter=mlflow reporter.mlflow.tracking_uri=sqlite:///{tmp}/link.db", names: link.db, links: {link.db: "{tmp}/nothing/m.db"}}
- {id: store_lock_folder_proc, args: "+reporter=mlflow reporter.mlflow.tracking_uri=sqlite:////proc/swarmlab.db", names: reporter.mlflow.tracking_uri}
- {id: store_lock_folder_sys, args: "+reporter=mlflow reporter.mlflow.tracking_uri=sqlite:////sys/swarmlab.db", names: reporter.mlflow.tracking_uri}
- {id: store_a_fifo, args: "+reporter=mlflow reporter.mlflow.tracking_uri=sqlite:///{tmp}/pipe.db", names: pipe.db, fifo: pipe.db}
- {id: store_dev_null, args: "+reporter=mlflow reporter.mlflow.tracking_uri=sqlite:////dev/null", names: /dev/null}
- {id: store_empty_path, args: "+reporter=mlflow reporter.mlflow.tracking_uri=sqlite:///", names: reporter.mlflow.tracking_uri}
- {id: store_text_file, args: "+reporter=mlflow reporter.mlflow.tracking_uri=sqlite:///{tmp}/notes.db", names: notes.db, files: {notes.db: "some notes, not a database\n"}}
- {id: store_unknown_scheme, args: "+reporter=mlflow reporter.mlflow.tracking_uri=ftp://example.org/store", names: reporter.mlflow.tracking_uri}
- {id: store_file_scheme_under_file, args: "+reporter=mlflow reporter.mlflow.tracking_uri=file://{tmp}/file/mlruns", names: reporter.mlflow.tracking_uri, files: {file: x}}
- {id: store_env_unknown_scheme, args: "+reporter=mlflow", names: MLFLOW_TRACKING_URI, env: {MLFLOW_TRACKING_URI: "bogus://x"}}
- {id: store_lock_seconds_zero, args: "+reporter=mlflow reporter.mlflow.lock_seconds=0", names: reporter.mlflow.lock_seconds}
- {id: store_timeout_inf, args: "+reporter=mlflow reporter.mlflow.timeout_seconds=inf", names: reporter.mlflow.timeout_seconds}
- {id: store_experiment_name_spaces, args: "+reporter=mlflow reporter.mlflow.experiment_name='   '", names: reporter.mlflow.experiment_name}

# ---------------------------------------------------------------- Hydra's own errors and paths
- {id: config_name_unknown, args: "--config-name nope", names: --config-name}
- {id: config_name_short_unknown, args: "-cn nope", names: nope}
- {id: config_name_missing_value, args: "--config-name", names: --config-name}
- {id: config_path_missing, args: "--config-path {tmp}/noconf", names: --config-path}
- {id: config_path_short_missing, args: "-cp {tmp}/noconf", names: noconf}
- {id: config_path_a_file, args: "--config-path {tmp}/file", names: --config-path, files: {file: x}}
- {id: config_dir_missing, args: "--config-dir {tmp}/noconf", names: --config-dir}
- {id: cfg_unknown, args: "--cfg nope", names: --cfg}
- {id: cfg_missing_value, args: "--cfg", names: --cfg}
- {id: unknown_flag, args: "--frobnicate", names: --frobnicate}
- {id: unknown_short_flag, args: "-z", names: -z}
- {id: experimental_rerun_missing, args: "--experimental-rerun {tmp}/nope.pickle", names: --experimental-rerun}
- {id: run_dir_unquoted_space, args: "hydra.run.dir={tmp}/a b", names: hydra.run.dir}
- {id: run_dir_non_ascii, args: "hydra.run.dir={tmp}/résultats", names: hydra.run.dir}
- {id: sweep_dir_unquoted_space, args: "-m seed=1,2 hydra.sweep.dir={tmp}/my sweep", names: hydra.sweep.dir}
- {id: resume_unquoted_space, args: "resume={tmp}/my run", names: resume}
- {id: artifact_unquoted_space, args: "+reporter=mlflow reporter.mlflow.artifact_location={tmp}/my art", names: reporter.mlflow.artifact_location}
- {id: override_unclosed_bracket, args: "spawns.train=[0,1", names: spawns.train}
- {id: override_unclosed_quote, args: "hydra.run.dir=\"'{tmp}/x\"", names: hydra.run.dir}
- {id: override_bad_interpolation, args: "hydra.run.dir=${nope.nothing}", names: hydra.run.dir}
- {id: override_equals_only, args: "=5", names: "=5"}
- {id: override_key_with_space, args: "'world.n agents=3'", names: world.n agents}
- {id: override_delete_missing, args: "~world.nothing", names: world.nothing}
- {id: override_add_existing, args: "+seed=3", names: seed}
- {id: override_null_group, args: "world=null", names: world}
- {id: run_dir_proc, args: "hydra.run.dir=/proc/swarmlab_run", names: hydra.run.dir}
- {id: job_chdir_text, args: "hydra.job.chdir=sometimes", names: hydra.job.chdir}

# ---------------------------------------------------------------- plugins misbehaving
- {id: plugin_wrong_arity, args: "fitness=wrong_arity", names: wrong_arity, plugins: [wrong_arity]}
- {id: plugin_kernel_raises, args: "fitness=kernel_raises", names: kernel_raises, plugins: [kernel_raises]}
- {id: plugin_reduce_raises, args: "fitness=reduce_raises", names: reduce_raises, plugins: [bad_fitness]}
- {id: plugin_kernel_raises_joblib, args: "fitness=kernel_raises evaluator=joblib evaluator.n_jobs=2", names: kernel_raises, plugins: [kernel_raises]}
- {id: plugin_reduce_raises_joblib, args: "fitness=reduce_raises evaluator=joblib evaluator.n_jobs=2", names: reduce_raises, plugins: [bad_fitness]}
- {id: plugin_exit_at_import, args: "epochs=1", names: exit_at_import, plugins: [exit_at_import]}
- {id: plugin_exit0_at_import, args: "epochs=1", names: exit0_at_import, plugins: [exit0_at_import]}
- {id: plugin_interrupt_at_import, args: "epochs=1", names: interrupt_at_import, plugins: [interrupt_at_import]}
- {id: plugin_no_features, args: "fitness=no_features", names: no_features, plugins: [no_features]}
- {id: plugin_exit_evaluate, tool: evaluate, args: "genome={seven} spawns=1..2", names: exit_at_import, plugins: [exit_at_import]}
- {id: plugin_interrupt_report, tool: report, args: "{run} mlflow=false test= out={tmp}/rep", names: interrupt_at_import, plugins: [interrupt_at_import]}
- {id: plugin_exit_plots, tool: plots, args: "{run}", names: exit_at_import, plugins: [exit_at_import]}
- {id: plugin_wrong_arity_evaluate, tool: evaluate, args: "genome={seven} spawns=1..2 fitness=wrong_arity", names: wrong_arity, plugins: [wrong_arity]}
- {id: plugin_nan_evaluate, tool: evaluate, args: "genome={seven} spawns=1..2 fitness=nan_fitness", names: nan_fitness, plugins: [bad_fitness]}
- {id: plugin_env_dir_a_file, args: "epochs=1", names: SWARMLAB_PLUGINS, files: {notadir: x}, env: {SWARMLAB_PLUGINS: "{tmp}/notadir"}}
- {id: plugin_env_dir_missing_evaluate, tool: evaluate, args: "genome={seven}", names: SWARMLAB_PLUGINS, env: {SWARMLAB_PLUGINS: "{tmp}/nowhere"}}

# ---------------------------------------------------------------- unbounded EONS settings
- {id: eons_num_mutations_huge, args: "controller=snn optimizer=eons optimizer.num_mutations=1000000000", names: optimizer.num_mutations}
- {id: eons_num_mutations_negative, args: "controller=snn optimizer=eons optimizer.num_mutations=-1", names: optimizer.num_mutations}
- {id: eons_starting_edges_huge, args: "controller=snn optimizer=eons optimizer.starting_edges=100000000", names: optimizer.starting_edges}
- {id: eons_starting_nodes_huge, args: "controller=snn optimizer=eons optimizer.starting_nodes=100000000", names: optimizer.starting_nodes}
- {id: eons_starting_edges_negative, args: "controller=snn optimizer=eons optimizer.starting_edges=-3", names: optimizer.starting_edges}
- {id: eons_random_factor_above_one, args: "controller=snn optimizer=eons optimizer.random_factor=5", names: optimizer.random_factor}
- {id: eons_restart_keep_huge, args: "controller=snn optimizer=eons optimizer.restart_keep=100000", names: optimizer.restart_keep}

# ---------------------------------------------------------------- messages that must name the right field
- {id: arena_too_small_for_agents, args: "world.arena_size=0.5 world.n_agents=50", names: world.arena_size}
- {id: window_vs_ticks_both, args: "world.ticks=20 fitness.window=30", names: fitness.window}
- {id: per_epoch_vs_pool, args: "spawns.per_epoch=5 spawns.train_pool=[0,1]", names: spawns.per_epoch}
- {id: snn_with_cmaes, args: "controller=snn", names: optimizer}
- {id: pre_vs_cycles, args: "controller=snn optimizer=eons encoder.cycles=1 decoder.cycles=0", names: decoder.cycles}
- {id: rounding_above_one, args: "controller.rounding=1.5", names: controller.rounding}
- {id: agent_radius_vs_arena, args: "world.agent_radius=3 world.arena_size=4", names: world.arena_size}
- {id: popsize_text, args: "optimizer.popsize=lots", names: optimizer.popsize}

# ---------------------------------------------------------------- resume and run directories
- {id: resume_a_file, args: "resume={tmp}/file", names: resume, files: {file: x}}
- {id: resume_dangling_link, args: "resume={tmp}/gone", names: resume, links: {gone: "{tmp}/nothing"}}
- {id: resume_checkpoint_a_folder, args: "resume={tmp}/r/checkpoint.npz", names: resume, dirs: [r/checkpoint.npz]}
- {id: resume_empty, args: "resume=", names: resume}
- {id: resume_finished_run, args: "resume={run}", names: "{run}"}
- {id: resume_finished_changed, args: "resume={run} world.n_agents=12", names: "{run}"}
- {id: resume_overrides_broken, args: "resume={tmp}/r", names: overrides.yaml, files: {r/.hydra/overrides.yaml: "- [unclosed\n", r/checkpoint.npz: "x"}}
- {id: resume_overrides_not_list, args: "resume={tmp}/r", names: overrides.yaml, files: {r/.hydra/overrides.yaml: "a: 1\n", r/checkpoint.npz: "x"}}
- {id: run_dir_finished, args: "hydra.run.dir={run}", names: hydra.run.dir}
- {id: run_dir_a_file, args: "hydra.run.dir={tmp}/file", names: hydra.run.dir, files: {file: x}}
- {id: run_dir_dangling, args: "hydra.run.dir={tmp}/gone", names: hydra.run.dir, links: {gone: "{tmp}/nothing"}}
- {id: run_dir_locked_checkpoint_broken, args: "hydra.run.dir={tmp}/r", names: checkpoint, files: {r/checkpoint.npz: "garbage"}}

# ---------------------------------------------------------------- swarmlab-evaluate
- {id: eval_output_under_file, tool: evaluate, args: "genome={seven} spawns=1..2 output={tmp}/file/out.json", names: output, files: {file: x}}
- {id: eval_output_a_folder, tool: evaluate, args: "genome={seven} spawns=1..2 output={tmp}/d", names: output, dirs: [d]}
- {id: eval_output_dangling, tool: evaluate, args: "genome={seven} spawns=1..2 output={tmp}/gone/out.json", names: output, links: {gone: "{tmp}/nothing"}}
- {id: eval_output_proc, tool: evaluate, args: "genome={seven} spawns=1..2 output=/proc/out.json", names: output}
- {id: eval_genome_empty, tool: evaluate, args: "genome=", names: genome}
- {id: eval_genome_dangling, tool: evaluate, args: "genome={tmp}/gone.json", names: gone.json, links: {gone.json: "{tmp}/nothing.json"}}
- {id: eval_genome_fifo, tool: evaluate, args: "genome={tmp}/pipe.json spawns=1..2", names: pipe.json, fifo: pipe.json}
- {id: eval_genome_dev_zero, tool: evaluate, args: "genome=/dev/zero spawns=1..2", names: /dev/zero}
- {id: eval_genome_checkpoint, tool: evaluate, args: "genome={run}/checkpoint.npz spawns=1..2", names: checkpoint.npz}
- {id: eval_genome_config_yaml, tool: evaluate, args: "genome={run}/.hydra/config.yaml spawns=1..2", names: config.yaml}
- {id: eval_genome_run_config_broken, tool: evaluate, args: "genome={run}/best_genome.json spawns=1..2", names: config.yaml, files: {run/.hydra/config.yaml: "world: [unclosed\n"}}
- {id: eval_genome_deep_json, tool: evaluate, args: "genome={tmp}/g.json spawns=1..2", names: g.json, deep_json: g.json}
- {id: eval_spawns_float, tool: evaluate, args: "genome={seven} spawns=1.5..3", names: spawns}
- {id: eval_spawns_huge_list_value, tool: evaluate, args: "genome={seven} spawns=[99999999999999999999999]", names: spawns}
- {id: eval_spawns_train_empty_run, tool: evaluate, args: "genome={run}/best_genome.json spawns=validation", names: spawns.validation}
- {id: eval_world_ticks_zero, tool: evaluate, args: "genome={seven} spawns=1..2 world.ticks=0", names: world.ticks}
- {id: eval_sweep_syntax, tool: evaluate, args: "genome={seven} spawns=1..2 world.n_agents=10,12", names: world.n_agents}
- {id: eval_help_typo, tool: evaluate, args: "--hepl", names: --hepl}
- {id: eval_unquoted_space_override, tool: evaluate, args: "genome={seven} spawns=1..2 world.n_agents=1 0", names: "argument '0'"}
- {id: eval_genome_nan_in_run, tool: evaluate, args: "genome={tmp}/g.json spawns=1..2", names: "genome[0]", files: {g.json: '{"controller": "symbolic", "genome": [NaN, 0.5, 0.5, 0.5]}'}}

# ---------------------------------------------------------------- swarmlab-animate (and the genomes evaluate refuses)
- {id: anim_genes_above_one, tool: animate, args: "genome={tmp}/g.json ticks=2", names: "genome[0]", files: {g.json: '{"controller": "symbolic", "genome": [2.0, 0.5, 0.5, 0.5]}'}}
- {id: anim_genes_nan, tool: animate, args: "genome={tmp}/g.json ticks=2", names: "genome[1]", files: {g.json: '{"controller": "symbolic", "genome": [0.5, NaN, 0.5, 0.5]}'}}
- {id: anim_genes_three, tool: animate, args: "genome={tmp}/g.json ticks=2", names: g.json, files: {g.json: '{"controller": "symbolic", "genome": [0.5, 0.5, 0.5]}'}}
- {id: anim_genes_bool, tool: animate, args: "genome={tmp}/g.json ticks=2", names: "genome[0]", files: {g.json: '{"controller": "symbolic", "genome": [true, 0.5, 0.5, 0.5]}'}}
- {id: anim_genes_string, tool: animate, args: "genome={tmp}/g.json ticks=2", names: "genome[0]", files: {g.json: '{"controller": "symbolic", "genome": ["0.5", 0.5, 0.5, 0.5]}'}}
- {id: anim_no_genome_key, tool: animate, args: "genome={tmp}/g.json ticks=2", names: g.json, files: {g.json: '{"controller": "symbolic"}'}}
- {id: anim_not_json, tool: animate, args: "genome={tmp}/g.json ticks=2", names: g.json, files: {g.json: "{not json"}}
- {id: anim_network_bad_edge, tool: animate, args: "genome={tmp}/net.json ticks=2", names: "99", network: {file: net.json, edge_to: 99}}
- {id: anim_network_threshold_high, tool: animate, args: "genome={tmp}/net.json ticks=2", names: Threshold, network: {file: net.json, threshold: 5000.0}}
- {id: anim_network_weight_low, tool: animate, args: "genome={tmp}/net.json ticks=2", names: Weight, network: {file: net.json, weight: -9999.0}}
- {id: anim_out_wrong_extension, tool: animate, args: "genome={seven} ticks=2 out={tmp}/a.avi", names: out}
- {id: anim_out_under_file, tool: animate, args: "genome={seven} ticks=2 out={tmp}/file/a.mp4", names: out, files: {file: x}}
- {id: anim_out_a_folder, tool: animate, args: "genome={seven} ticks=2 out={tmp}/d.mp4", names: out, dirs: [d.mp4]}
- {id: anim_out_dangling, tool: animate, args: "genome={seven} ticks=2 out={tmp}/gone/a.mp4", names: out, links: {gone: "{tmp}/nothing"}}
- {id: anim_agent_beyond_swarm, tool: animate, args: "genome={seven} ticks=2 agent=500", names: agent}
- {id: anim_every_zero, tool: animate, args: "genome={seven} every=0", names: every}
- {id: anim_trail_negative, tool: animate, args: "genome={seven} trail=-1", names: trail}
- {id: anim_width_small, tool: animate, args: "genome={seven} width=10", names: width}
- {id: anim_fps_zero, tool: animate, args: "genome={seven} fps=0", names: fps}
- {id: anim_ticks_zero, tool: animate, args: "genome={seven} ticks=0", names: ticks}
- {id: anim_spawn_negative, tool: animate, args: "genome={seven} spawn=-1", names: spawn}
- {id: anim_unknown_key_override, tool: animate, args: "genome={seven} ticks=2 world.nagents=3", names: nagents}
- {id: anim_stray_argument, tool: animate, args: "genome={seven} stray", names: stray}
- {id: anim_genome_missing, tool: animate, args: "ticks=2", names: genome}

# ---------------------------------------------------------------- swarmlab-viewer (the same genome check as evaluate)
- {id: view_genes_above_one, tool: viewer, args: "genome={tmp}/g.json", names: "genome[0]", files: {g.json: '{"controller": "symbolic", "genome": [2.0, 0.5, 0.5, 0.5]}'}}
- {id: view_genes_infinity, tool: viewer, args: "genome={tmp}/g.json", names: "genome[2]", files: {g.json: '{"controller": "symbolic", "genome": [0.5, 0.5, Infinity, 0.5]}'}}
- {id: view_genes_five, tool: viewer, args: "genome={tmp}/g.json", names: g.json, files: {g.json: '{"controller": "symbolic", "genome": [0.5, 0.5, 0.5, 0.5, 0.5]}'}}
- {id: view_genes_null, tool: viewer, args: "genome={tmp}/g.json", names: "genome[0]", files: {g.json: '{"controller": "symbolic", "genome": [null, 0.5, 0.5, 0.5]}'}}
- {id: view_json_list, tool: viewer, args: "genome={tmp}/g.json", names: g.json, files: {g.json: "[0.5, 0.5, 0.5, 0.5]"}}
- {id: view_empty_file, tool: viewer, args: "genome={tmp}/g.json", names: g.json, files: {g.json: ""}}
- {id: view_network_delay_high, tool: viewer, args: "genome={tmp}/net.json", names: Delay, network: {file: net.json, delay: 100000.0}}
- {id: view_network_bad_edge, tool: viewer, args: "genome={tmp}/net.json", names: "99", network: {file: net.json, edge_to: 99}}
- {id: view_agent_beyond_swarm, tool: viewer, args: "genome={seven} agent=500", names: agent}
- {id: view_trail_text, tool: viewer, args: "genome={seven} trail=long", names: trail}
- {id: view_out_wrong_extension, tool: viewer, args: "genome={seven} out={tmp}/v.txt", names: out}
- {id: view_out_under_file, tool: viewer, args: "genome={seven} out={tmp}/file/v.mp4", names: out, files: {file: x}}
- {id: view_unknown_flag, tool: viewer, args: "genome={seven} --fullscreen", names: --fullscreen}
- {id: view_genome_folder, tool: viewer, args: "genome={tmp}", names: genome}
- {id: view_world_bad, tool: viewer, args: "genome={seven} world.n_agents=0", names: world.n_agents}

# ---------------------------------------------------------------- swarmlab-report
- {id: report_no_arguments, tool: report, args: "", names: usage}
- {id: report_dir_missing, tool: report, args: "{tmp}/nowhere mlflow=false", names: nowhere}
- {id: report_dir_a_file, tool: report, args: "{tmp}/file mlflow=false", names: file, files: {file: x}}
- {id: report_dir_empty, tool: report, args: "{tmp}/empty mlflow=false", names: empty, dirs: [empty]}
- {id: report_mlflow_text, tool: report, args: "{run} mlflow=maybe", names: mlflow}
- {id: report_test_text, tool: report, args: "{run} mlflow=false test=abc", names: test}
- {id: report_test_reversed, tool: report, args: "{run} mlflow=false test=5..2", names: test}
- {id: report_test_negative, tool: report, args: "{run} mlflow=false test=[-1]", names: test}
- {id: report_out_a_file, tool: report, args: "{run} mlflow=false test= out={tmp}/file", names: out, files: {file: x}}
- {id: report_out_dangling, tool: report, args: "{run} mlflow=false test= out={tmp}/gone", names: out, links: {gone: "{tmp}/nothing"}}
- {id: report_out_proc, tool: report, args: "{run} mlflow=false test= out=/proc/swarmlab_report", names: out}
- {id: report_parent_not_mlflow_store, tool: report, args: "parent=abc123 tracking_uri=sqlite:///{tmp}/other.db", names: other.db, sqlite: other.db}
- {id: report_experiment_memory_store, tool: report, args: "experiment=x tracking_uri=sqlite:///:memory:", names: tracking_uri}
- {id: report_tracking_uri_bogus, tool: report, args: "experiment=x tracking_uri=bogus://x", names: tracking_uri}
- {id: report_parent_and_dir, tool: report, args: "{run} parent=abc mlflow=false", names: parent}
- {id: report_unknown_key, tool: report, args: "{run} colour=red", names: colour}
- {id: report_unknown_flag, tool: report, args: "{run} --verbose", names: --verbose}
- {id: report_summary_huge_epochs, tool: report, args: "{run} mlflow=false test= out={tmp}/rep", names: epochs, files: {run/summary.json: '{"epochs": -4}'}}
- {id: report_history_broken, tool: report, args: "{run} mlflow=false test= out={tmp}/rep", names: history.jsonl, files: {run/history.jsonl: "{not json\n"}}
- {id: report_history_empty, tool: report, args: "{run} mlflow=false test= out={tmp}/rep", names: history.jsonl, files: {run/history.jsonl: ""}}
- {id: report_config_other_version, tool: report, args: "{run} mlflow=false test= out={tmp}/rep", names: config.yaml, files: {run/.hydra/config.yaml: "seed: 1\nworld: plane\nfitness: circliness\ncontroller: symbolic\n"}}
- {id: report_config_a_folder, tool: report, args: "{run} mlflow=false test= out={tmp}/rep", names: config.yaml, rm: [run/.hydra/config.yaml], dirs: [run/.hydra/config.yaml]}
- {id: report_heldout_scores_inf, tool: report, args: "{run} mlflow=false test= out={tmp}/rep", names: test.json, files: {run/test.json: '{"scores": [Infinity]}'}}

# ---------------------------------------------------------------- swarmlab-plots
- {id: plots_dir_missing, tool: plots, args: "{tmp}/nowhere", names: nowhere}
- {id: plots_dir_a_file, tool: plots, args: "{tmp}/file", names: file, files: {file: x}}
- {id: plots_dir_empty, tool: plots, args: "{tmp}/empty", names: history.jsonl, dirs: [empty]}
- {id: plots_history_a_folder, tool: plots, args: "{run}", names: history.jsonl, rm: [run/history.jsonl], dirs: [run/history.jsonl]}
- {id: plots_history_fifo, tool: plots, args: "{run}", names: history.jsonl, rm: [run/history.jsonl], fifo: run/history.jsonl}
- {id: plots_history_dangling, tool: plots, args: "{run}", names: history.jsonl, rm: [run/history.jsonl], links: {run/history.jsonl: "{tmp}/nothing"}}
- {id: plots_summary_broken, tool: plots, args: "{run}", names: summary.json, files: {run/summary.json: "{oops"}}
- {id: plots_heldout_broken, tool: plots, args: "{run}", names: test.json, files: {run/test.json: "{oops"}}
- {id: plots_config_other_version, tool: plots, args: "{run}", names: config.yaml, files: {run/.hydra/config.yaml: "seed: x\n"}}
- {id: plots_figures_a_file, tool: plots, args: "{run}", names: figures, files: {run/figures: x}}
- {id: plots_figures_dangling, tool: plots, args: "{run}", names: figures, links: {run/figures: "{tmp}/nothing"}}
- {id: plots_key_value, tool: plots, args: "{run} out=x", names: out}
- {id: plots_genome_wrong_length, tool: plots, args: "{run}", names: best_genome.json, files: {run/best_genome.json: '{"controller": "symbolic", "genome": [0.5]}'}}

# ---------------------------------------------------------------- swarmlab-archive
- {id: archive_no_arguments, tool: archive, args: "", names: RUN_DIR}
- {id: archive_two_dirs, tool: archive, args: "{run} {run}", names: RUN_DIR}
- {id: archive_dir_missing, tool: archive, args: "{tmp}/nowhere", names: nowhere}
- {id: archive_dir_a_file, tool: archive, args: "{tmp}/file", names: file, files: {file: x}}
- {id: archive_not_qd_run, tool: archive, args: "{run}", names: archive}
- {id: archive_clusters_zero, tool: archive, args: "{run} clusters=0", names: clusters}
- {id: archive_clusters_text, tool: archive, args: "{run} clusters=few", names: clusters}
- {id: archive_clusters_huge, tool: archive, args: "{run} clusters=99999999999999999999", names: clusters}
- {id: archive_out_under_file, tool: archive, args: "{run} out={tmp}/file/arch", names: out, files: {file: x}}
- {id: archive_unknown_flag, tool: archive, args: "{run} --all", names: --all}
- {id: archive_broken_archive_file, tool: archive, args: "{run}", names: archive, files: {run/archive.json: "{broken"}}
- {id: archive_empty_dir, tool: archive, args: "{tmp}/empty", names: empty, dirs: [empty]}

# ---------------------------------------------------------------- more of the main command's inputs
- {id: tags_not_mapping, args: "tags=5", names: tags}
- {id: verbose_text, args: "verbose=loud", names: verbose}
- {id: animate_text, args: "animate=sometimes", names: animate}
- {id: cache_scores_text, args: "cache_scores=maybe", names: cache_scores}
- {id: check_resources_text, args: "check_resources=perhaps", names: check_resources}
- {id: reporter_list_unknown, args: "reporter=[history,nope]", names: reporter=nope}
- {id: reporter_delete_unknown, args: "~reporter.nope", names: reporter.nope}
- {id: descriptor_unknown, args: "descriptor=nope", names: descriptor=nope}
- {id: qd_without_descriptor, args: "optimizer=map_elites", names: descriptor}
- {id: qd_bins_zero, args: "optimizer=map_elites descriptor=swarm optimizer.bins=[0,5]", names: optimizer.bins}
- {id: qd_batch_zero, args: "optimizer=map_elites descriptor=swarm optimizer.batch_size=0", names: optimizer.batch_size}
- {id: dask_n_workers_zero, args: "evaluator=dask evaluator.n_workers=0", names: evaluator.n_workers}
- {id: dask_timeout_zero, args: "evaluator=dask evaluator.timeout=0", names: evaluator.timeout}
- {id: dask_cluster_unknown, args: "evaluator=dask evaluator.cluster=nope", names: evaluator.cluster}
- {id: dask_address_bad, args: "evaluator=dask evaluator.address=nope://x", names: evaluator.address}
- {id: dask_chunks_negative, args: "evaluator=dask evaluator.chunks=-1", names: evaluator.chunks}
- {id: joblib_eval_n_jobs_text, args: "evaluator=joblib evaluator.n_jobs=two", names: evaluator.n_jobs}
- {id: world_ticks_text, args: "world.ticks=long", names: world.ticks}
- {id: spawns_not_mapping, args: "spawns=5", names: spawns}
- {id: spawns_test_text, args: "spawns.test=all", names: spawns.test}
