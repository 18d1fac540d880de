/* Memory of the STM32F405 as QEMU's netduinoplus2 maps it (the Crazyflie 2.x main MCU):
   1 MB flash, the 128 KB of contiguous SRAM (SRAM1 + SRAM2). The 64 KB CCM is not used. */
MEMORY
{
  FLASH : ORIGIN = 0x08000000, LENGTH = 1024K
  RAM   : ORIGIN = 0x20000000, LENGTH = 128K
}
