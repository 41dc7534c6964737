"""The main demo (README main command): virtual bus + Python device emulator + the C++ host on a scene."""
