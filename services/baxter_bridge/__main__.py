from motive.service import main
from services.baxter_bridge.service import BaxterBridge

raise SystemExit(main(BaxterBridge))
