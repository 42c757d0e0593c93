"""The synthetic recording the API tests share (its id, and how it is made)."""

SYN_SEQ = "2000_01_01_drive_0003_sync"
SYN_SEED = 1
SYN_FRAMES = 3
