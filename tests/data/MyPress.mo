within;
model MyLinearPress "The linear press with shorter muscles, written by a user"
  extends NeuroMechanic.Examples.LinearPress(L0 = 0.25);
end MyLinearPress;
