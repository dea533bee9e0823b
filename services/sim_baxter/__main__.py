from motive.service import main
from services.sim_baxter.service import SimService

raise SystemExit(main(SimService))
