// The LCM channels the components talk on (README "LCM channels" lists their types and rates).
#pragma once

namespace chore::channels {
// the plant
inline constexpr const char* kState = "CHORE_ROBOT_STATE";            // robot_state_t, 1 kHz
inline constexpr const char* kContacts = "CHORE_PLANT_CONTACTS";      // contact_sensor_t, 100 Hz while in contact
// the controller
inline constexpr const char* kCommand = "CHORE_JOINT_COMMAND";        // joint_command_t, 1 kHz
inline constexpr const char* kStatus = "CHORE_CONTROLLER_STATUS";     // controller_status_t, 100 Hz
// the executive
inline constexpr const char* kConfig = "CHORE_CONTROLLER_CONFIG";     // controller_config_t, on change
inline constexpr const char* kDisturbance = "CHORE_PLANT_DISTURBANCE";  // plant_disturbance_t (fault injection)
inline constexpr const char* kTool = "CHORE_PLANT_TOOL";              // plant_tool_t, grasp and stow
inline constexpr const char* kPlanRequest = "CHORE_PLAN_REQUEST";     // plan_request_t
inline constexpr const char* kEvent = "CHORE_MISSION_EVENT";          // mission_event_t
// the planner
inline constexpr const char* kPlanResponse = "CHORE_PLAN_RESPONSE";   // plan_response_t
// chore send
inline constexpr const char* kMissionCommand = "CHORE_MISSION_COMMAND";  // mission_command_t
}  // namespace chore::channels
