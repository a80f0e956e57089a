// systemd notify for hatchd run (issue 8 "systemd"): filled in by the systemd work.
#pragma once
