// labyrinth's line protocol for an Arduino driving the board's two servos.
//
//   host -> board:  "S <channel> <pulse_us>\n"   channel 0 = outer axis (pin 9), 1 = inner (pin 10)
//   board -> host:  "READY\n" once after reset (opening the port resets most boards)
//
// Pulses outside 900..2100 us are ignored. Without a command for 500 ms the servos go to
// 1500 us (level), a second line of defence if the host dies.

#include <Servo.h>

const int PINS[2] = {9, 10};
const unsigned long TIMEOUT_MS = 500;
Servo servos[2];
char line[32];
byte length = 0;
unsigned long lastCommand = 0;

void setup() {
  Serial.begin(115200);
  for (int i = 0; i < 2; i++) {
    servos[i].attach(PINS[i]);
    servos[i].writeMicroseconds(1500);
  }
  Serial.println("READY");
  lastCommand = millis();
}

void handle(char *text) {
  int channel, pulse;
  if (sscanf(text, "S %d %d", &channel, &pulse) == 2 && channel >= 0 && channel < 2 &&
      pulse >= 900 && pulse <= 2100) {
    servos[channel].writeMicroseconds(pulse);
    lastCommand = millis();
  }
}

void loop() {
  while (Serial.available() > 0) {
    char c = Serial.read();
    if (c == '\n') {
      line[length] = 0;
      handle(line);
      length = 0;
    } else if (length < sizeof(line) - 1) {
      line[length++] = c;
    }
  }
  if (millis() - lastCommand > TIMEOUT_MS) {
    for (int i = 0; i < 2; i++) servos[i].writeMicroseconds(1500);
    lastCommand = millis();
  }
}
