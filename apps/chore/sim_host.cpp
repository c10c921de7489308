#include "sim_host.hpp"

#include "chore/bus.hpp"
#include "chore/error.hpp"
#include "chore/home_world.hpp"
#include "chore/knowledge.hpp"
#include "chore/nodes.hpp"
#include "chore/plant.hpp"
#include "chore/planner_service.hpp"
#include "sim_world.hpp"

namespace chore::cli {

SimHost::SimHost(lcm::LCM& lcm, const home::Home& home, const std::string& variant, const std::string& integrator,
                 const std::string& kb_path, const FaultSpec* faults, const std::string& target, unsigned mission_seed)
    : model_(loadUrdf(defaultUrdfPath())), bus_(std::make_unique<Bus>(lcm)) {
  world_channels_ = {bus_->channel(channels::kState), bus_->channel(channels::kContacts), bus_->channel(channels::kCommand),
                     bus_->channel(channels::kStatus)};
  const uint64_t seed = faults && faults->seed > 0 ? faults->seed : mission_seed;
  home::Home truth = home;  // the world as it is: the home description, or what the faults made of it
  if (faults && !faults->world.empty()) {
    FaultSpec f = *faults;
    f.seed = seed;
    moved_ = applyWorldFaults(truth, f, target);
  }
  Model plant_model = model_;  // the plant's masses, the controller's model's or off by the faults
  if (faults && faults->mass_error > 0) perturbModel(plant_model, static_cast<unsigned>(seed), faults->mass_error, 0.0);
  const PlantParams pp = missionPlantParams(parseIntegrator(integrator));
  plant_ = std::make_unique<Plant>(plant_model, pp);
  buildHome(*plant_, model_, truth, variant);
  ctrl_ = std::make_unique<ControllerNode>(*bus_, model_);
  ctrl_->setTorqueRateLimit(pp.torque_rate_limit, pp.dt);  // the robot's limit, kept by the controller's output
  pnode_ = std::make_unique<PlantNode>(*bus_, *plant_);
  planner_ = std::make_unique<PlannerService>(*bus_, kb_path.empty() ? kb::KnowledgeBase::defaultPath() : kb_path);
  if (faults) {
    std::string why;
    if (!bus_->setFaults(faults->transport, seed, &why)) throw UsageError("--faults: " + why);
    SensorFaults sf = faults->sensors;
    sf.seed = seed;
    pnode_->setSensorFaults(sf);
  }
}

SimHost::~SimHost() = default;

double SimHost::dt() const { return plant_->params().dt; }

void SimHost::step(lcm::LCM& lcm) {
  // In process (memq) every handle() answers one queued message, and a select before each is a
  // system call (an expensive one in this VM) that would find what is known. Queued are (memq
  // keeps what has a subscriber; the executive subscribes to all four) the messages the bus
  // delivered on the world's channels: the state and the contact message the plant sent with
  // it, what the controller sent while handling them (the command, the 100 Hz status), and what
  // the bus held before and releases now. Those are handled one by one, counted. Anything else
  // the bus delivered (the executive's events, configurations, plans) is drained with selects.
  auto world = [&] {
    long n = 0;
    for (int c : world_channels_) n += bus_->delivered(c);
    return n;
  };
  long before = world();
  bus_->advance(std::llround(plant_->time() * 1e6));
  pnode_->publishState();
  long queued = world() - before;
  while (queued > 0) {
    before = world();
    lcm.handle();
    queued += world() - before - 1;
  }
  const long others = bus_->deliveredTotal() - world();
  if (others != drained_) {
    while (lcm.handleTimeout(0) > 0) {
    }
    drained_ = bus_->deliveredTotal() - world();
  }
  plant_->step();
}

void SimHost::untilPlanResponse(lcm::LCM& lcm, const std::function<bool()>& answered) {
  // the service answers within the same dispatch
  for (int k = 0; k < 1000 && !answered(); ++k) lcm.handleTimeout(0);
}

void SimHost::stopController() { ctrl_.reset(); }

nlohmann::json runInProcess(MissionRequest req, const FaultSpec* faults) {
  const ParsedCommand pc = checkMission(req);  // a bad command or input before the world is built
  const std::shared_ptr<const home::Home> home = loadHomeFile(req.home_path);
  lcm::LCM lcm("memq://");
  if (!lcm.good()) throw std::runtime_error("cannot create the in-process LCM (memq://)");
  SimHost host(lcm, *home, req.variant, req.integrator, req.kb_path, faults && faults->any() ? faults : nullptr, pc.target, req.seed);
  if (faults && faults->any()) {
    req.faults = faultsJson(*faults);
    if (!host.worldMoved().empty()) req.faults["world_moved"] = host.worldMoved();
  }
  req.lcm = &lcm;
  req.bus = &host.bus();
  req.lockstep = &host;
  return runMission(req);
}

}  // namespace chore::cli
