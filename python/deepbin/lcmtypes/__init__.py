"""deepbin.lcmtypes: the run's LCM message types (lcmtypes/*.lcm) as lcm-gen --python made them
at build time (in deepbin.lcmtypes.deepbin), re-exported here. Decode a recorded run with the
``lcm`` module: ``for event in lcm.EventLog(path): CHANNEL_TYPES[event.channel].decode(event.data)``."""

from deepbin.lcmtypes.deepbin import (grasp_action_t, grasp_candidate_t, grasp_candidates_t, item_pose_t,
                                      pile_state_t, sim_info_t, step_result_t)

# The channels of a run (src/transport/messages.hpp) and the type each carries.
CHANNEL_TYPES = {
    "DEEPBIN_PILE_STATE": pile_state_t,
    "DEEPBIN_CANDIDATES": grasp_candidates_t,
    "DEEPBIN_ACTION": grasp_action_t,
    "DEEPBIN_STEP_RESULT": step_result_t,
    "DEEPBIN_SIM_INFO": sim_info_t,
}

__all__ = ["grasp_action_t", "grasp_candidate_t", "grasp_candidates_t", "item_pose_t", "pile_state_t",
           "sim_info_t", "step_result_t", "CHANNEL_TYPES"]
