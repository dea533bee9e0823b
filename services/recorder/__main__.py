from motive.service import default_config_path, main
from services.recorder.service import RecorderService

if __name__ == "__main__":
    import sys

    argv = sys.argv[1:]
    default = default_config_path(__file__)
    if default and "--config" not in argv:
        argv = ["--config", default, *argv]
    raise SystemExit(main(RecorderService, argv))
