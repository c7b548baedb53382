"""The reviewer's screens: the main review screen and its dialogs."""
