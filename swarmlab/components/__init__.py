"""Imports every built-in component so each registers itself (plugins do the same)."""
import swarmlab.core.config  # noqa: F401  top-level schema
import swarmlab.components.archive  # noqa: F401
import swarmlab.components.controllers.snn  # noqa: F401
import swarmlab.components.controllers.symbolic  # noqa: F401
import swarmlab.components.decoders  # noqa: F401
import swarmlab.components.descriptors  # noqa: F401
import swarmlab.components.dynamics  # noqa: F401
import swarmlab.components.encoders  # noqa: F401
import swarmlab.components.evaluators  # noqa: F401
import swarmlab.components.fitness  # noqa: F401
import swarmlab.components.optimizers.cmaes  # noqa: F401
import swarmlab.components.optimizers.eons  # noqa: F401
import swarmlab.components.optimizers.eons_cma  # noqa: F401
import swarmlab.components.optimizers.qd  # noqa: F401
import swarmlab.components.reporters  # noqa: F401
import swarmlab.components.sensors  # noqa: F401
import swarmlab.components.world  # noqa: F401
