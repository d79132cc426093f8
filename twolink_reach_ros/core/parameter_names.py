"""
The names of every node's parameters (generated from control/node_parameters.py).

The nodes' tables are the home of every parameter; this copy of their names
lets the core's parameter-file reader (params.py), a layer below the tables,
tell a misspelt key from another node's parameter. Do not edit: run
tools/update-readme (a test fails when this file is not what it writes).
"""

#: the names of the arm's parameters, which every node has
ARM: tuple[str, ...] = (
    'link_length', 'link2_mass', 'inertia1', 'inertia2', 'max_torque1', 'max_torque2',
    'max_velocity1', 'max_velocity2', 'com_offset', 'joint_names', 'joint2_angle',
)

#: node name -> the names of its parameters, in its table's order
NODE_PARAMETERS: dict[str, tuple[str, ...]] = {
    'reach_server': ARM + (
        'sample_period', 'on_busy', 'preempt_lead', 'target_period', 'outside_domain',
        'max_trajectory_points', 'rest_velocity', 'joint_state_timeout', 'goal_tolerance',
        'stopped_velocity_tolerance', 'goal_time_tolerance', 'trajectory_effort', 'torque_margin',
        'max_corrections',
    ),
    'simulator': ARM + (
        'publish_rate', 'real_time_factor', 'initial_positions', 'trajectory_start_tolerance',
        'controller', 'kp', 'kd', 'plant_com_offset', 'plant_mass_scale', 'plant_inertia_scale',
        'plant_viscous_friction', 'torque_noise', 'position_noise', 'noise_seed',
        'integration_step',
    ),
    'recorder': ARM + (
        'output_dir', 'verdict_timeout', 'close_delay', 'max_run_duration', 'chunk_size',
        'flush_period', 'outside_file_size', 'outside_file_duration',
    ),
    'visualizer': ARM + (
        'link2_length', 'max_rate', 'refused_ghost_time', 'ghost_timeout',
    ),
    'bridge': ARM + (
        'port', 'address', 'topics',
    ),
}
