from motive.service import main
from services.motivation.service import MotivationService

raise SystemExit(main(MotivationService))
