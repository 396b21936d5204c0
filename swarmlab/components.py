"""Imports every built-in component so each registers itself (plugins do the same)."""
import swarmlab.config  # noqa: F401  top-level schema
import swarmlab.controllers.snn  # noqa: F401
import swarmlab.controllers.symbolic  # noqa: F401
import swarmlab.decoders  # noqa: F401
import swarmlab.dynamics  # noqa: F401
import swarmlab.encoders  # noqa: F401
import swarmlab.evaluators  # noqa: F401
import swarmlab.fitness  # noqa: F401
import swarmlab.loggers  # noqa: F401
import swarmlab.optimizers.cmaes  # noqa: F401
import swarmlab.optimizers.eons  # noqa: F401
import swarmlab.sensors  # noqa: F401
import swarmlab.tracking  # noqa: F401
import swarmlab.world  # noqa: F401
