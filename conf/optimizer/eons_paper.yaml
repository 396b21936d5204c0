# EONS with the paper's parameters spelled out (Zhu et al., Table II; data/eons_paper_params.json).
# `optimizer=eons` gives the same values from the schema's defaults; this option lists them in
# one place, as the starting point for variants. Rates of the mutation kinds are relative weights.
defaults:
  - base_eons
  - _self_

population_size: 100
starting_nodes: 10
starting_edges: 20
merge_rate: 0
multi_edges: 0
crossover_rate: 0.5
mutation_rate: 0.9
add_node_rate: 0.55
delete_node_rate: 0.45
add_edge_rate: 0.6
delete_edge_rate: 0.4
selection_type: tournament
tournament_size_factor: 0.1
tournament_best_net_factor: 0.9
random_factor: 0.10
num_mutations: 3
node_mutations: {Threshold: 1.0}
net_mutations: {}
edge_mutations: {Weight: 0.65, Delay: 0.35}
penalty: [1.0e-7, 1.0e-7]  # per neuron, per synapse
num_best: 4
# not in the paper's config (see swarmlab/components/optimizers/eons.py)
node_param_rate: 1.0
edge_param_rate: 1.0
crossover: neat_split
edge_redraws: 10
self_loops: true
randomize_template: true
distinct_parents: false
count_io_in_penalty: true
# beyond the paper, all off (see docs/beyond-the-paper.md)
restart_patience: 0
restart_min_delta: 0.0
restart_keep: 0
share_exponent: 0.0
distinct_elites: false
